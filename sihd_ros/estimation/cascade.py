"""The SIHD-2 velocity/acceleration cascade: a streaming state and a batch function."""

from __future__ import annotations

from typing import Optional

import numpy as np

from sihd_ros.estimation.arrays import Fields
from sihd_ros.estimation.inputs import ArrayLike, as_steps, block_inputs, Estimate
from sihd_ros.estimation.kernel import CascadeState, run_cascade
from sihd_ros.estimation.motion import JointMotion
from sihd_ros.estimation.params import CascadeParams


class Cascade:
    """Streaming SIHD-2 cascade for ``n_joints`` independent joints.

    Like ``scipy.signal.lfilter`` with its ``zi``, :meth:`run` continues from the
    current state, so feeding samples one at a time with :meth:`step` or all at
    once with :meth:`run` gives bit-identical results (same kernel).

    Args:
        params: Cascade parameters; may be replaced later, taking effect from
            the next sample: :meth:`retune` (bumpless) or ``cascade.params =``
            (the state as it is).
        n_joints: Number of joints (0: none yet, e.g. a node waiting for its
            first message to learn them).
        h: Default step for :meth:`step` (s).
    """

    def __init__(self, params: CascadeParams, n_joints: int,
                 h: float = 0.001) -> None:
        if n_joints < 0:
            raise ValueError(f'n_joints = {n_joints} must be >= 0')
        self.n_joints = int(n_joints)
        self.h = float(as_steps(h, (1, 1), np.ones(1, bool))[0, 0])
        self._state = np.zeros((self.n_joints, 4))
        self._pending = np.ones(self.n_joints, dtype=bool)
        self._last_input = np.full(self.n_joints, np.nan)
        #: Count of samples whose error was inside the first projector's
        #: domain (E = 1), per joint, for stage 1 and stage 2.
        self.inside_count = np.zeros((self.n_joints, 2), dtype=np.int64)
        self.params = params
        # Buffers of the one-sample path, so every step calls the kernel
        # with arrays of the same types and allocates only its outputs.
        self._sample = np.empty((1, self.n_joints))
        self._steps = np.empty((1, self.n_joints))
        self._no_reset = np.zeros((1, self.n_joints), dtype=bool)

    @property
    def params(self) -> CascadeParams:
        """The parameters in force."""
        return self._params

    @params.setter
    def params(self, params: CascadeParams) -> None:
        self._params = params
        #: The parameters and state in force, updated in place by the kernels: the
        #: fields of a :class:`~sihd_ros.estimation.kernel.CascadeState`.
        self.kernel_state: Fields = tuple(CascadeState(params.as_array(), self._state,
                                                       self._pending, self.inside_count,
                                                       self._last_input))

    @property
    def state(self) -> np.ndarray:
        """Copy of the (J, 4) state: stage-1 z1, z2, stage-2 z1, z2."""
        return self._state.copy()

    @property
    def initialised(self) -> np.ndarray:
        """Which joints have received their first input since the last reset."""
        return ~self._pending

    def reset(self, joints: Optional[ArrayLike] = None,
              position: Optional[ArrayLike] = None, velocity: ArrayLike = 0.0,
              acceleration: ArrayLike = 0.0) -> None:
        """Re-initialise chosen joints.

        Args:
            joints: Indices or boolean mask of the joints; all when None.
            position: Initial angle; when None the joint starts from its next
                input (docs/architecture.md §2).
            velocity: Initial velocity (stage-1 z2, and stage-2 z1).
            acceleration: Initial acceleration (stage-2 z2).
        """
        index = slice(None) if joints is None else np.asarray(joints)
        self._last_input[index] = np.nan
        self._state[index, 1] = velocity
        self._state[index, 2] = velocity
        self._state[index, 3] = acceleration
        if position is None:
            self._pending[index] = True
        else:
            self._state[index, 0] = position
            self._pending[index] = False

    def retune(self, params: CascadeParams) -> None:
        """Take new gains from the next sample, bumplessly: re-anchor each stage first.

        Under one set of gains a stage's stored error (its next input minus
        its z1) grows with that set's lag; new, stronger gains would correct
        the lag of the old ones at once, a jump of the estimate. So when the
        parameters change, each joint that has taken a sample since its last
        reset starts the new gains from the state every set of gains holds on
        a constant-rate input (zero error): stage 1 z1 = its last input + h·z2,
        stage 2 z1 = stage-1 z2 + h·z2 (h: :attr:`h`, the nominal step); the
        velocity and acceleration (the z2s) are kept.
        """
        if params != self._params:
            anchored = ~self._pending & np.isfinite(self._last_input)
            state = self._state[anchored]
            self._state[anchored, 0] = self._last_input[anchored] + self.h * state[:, 1]
            self._state[anchored, 2] = state[:, 1] + self.h * state[:, 3]
        self.params = params

    def motion(self) -> JointMotion:
        """Return every joint's state: stage-1 z1, z2 and stage-2 z2 (a copy)."""
        return JointMotion(self._state[:, 0].copy(), self._state[:, 1].copy(),
                           self._state[:, 3].copy(), ~self._pending)

    def start_from(self, motion: JointMotion) -> None:
        """Continue each known joint from ``motion``; the others wait for their next sample.

        Stage 1 takes (z1, z2) = (angle, velocity), stage 2 (z1, z2) = (velocity,
        acceleration): the state each stage converges to.
        """
        if motion.n_joints != self.n_joints:
            raise ValueError(f'a motion of {motion.n_joints} joint(s) does not fit '
                             f'{self.n_joints}')
        self.reset(~motion.known)
        self.reset(motion.known, motion.angle[motion.known], motion.velocity[motion.known],
                   motion.acceleration[motion.known])

    def run(self, y: ArrayLike, h: Optional[ArrayLike] = None,
            reset: Optional[np.ndarray] = None) -> Estimate:
        """Process a block of samples and return their estimates.

        Args:
            y: Angles, shape (T, J) or, for one joint, (T,). Non-finite values
                skip that joint's sample (state kept, outputs NaN).
            h: Steps: scalar, (T,) or (T, J); default the constructor's ``h``.
            reset: Optional (T, J) bool, re-initialise the joint at that sample.

        Returns:
            Estimates shaped like ``y``.
        """
        samples, steps, resets, one_joint = block_inputs(y, self.h if h is None else h,
                                                         reset, ~self._pending)
        shape = samples.shape
        position = np.empty(shape)
        velocity = np.empty(shape)
        acceleration = np.empty(shape)
        run_cascade(samples, steps, resets, self.kernel_state, position, velocity, acceleration)
        if one_joint:
            return Estimate(position[:, 0], velocity[:, 0], acceleration[:, 0])
        return Estimate(position, velocity, acceleration)

    def step(self, y: ArrayLike, h: Optional[ArrayLike] = None) -> Estimate:
        """Process one sample of every joint (the lean path of the 1 kHz node).

        Args:
            y: Length-J angles (NaN skips a joint).
            h: Step since the previous sample: scalar or length-J.

        Returns:
            Estimate of length-J arrays.
        """
        self._sample[0] = y
        self._steps[0] = self.h if h is None else h
        used = self._steps[0, ~self._pending]
        if not (np.isfinite(used).all() and (used > 0).all()):
            raise ValueError(f'h = {h!r} must be positive and finite')
        out = np.empty((3, 1, self.n_joints))
        run_cascade(self._sample, self._steps, self._no_reset, self.kernel_state, out[0],
                    out[1], out[2])
        return Estimate(out[0, 0], out[1, 0], out[2, 0])


def batch_cascade(y: ArrayLike, h: ArrayLike, params: Optional[CascadeParams] = None
                  ) -> Estimate:
    """Run the SIHD-2 cascade over whole signals (batch form of :class:`Cascade`).

    Args:
        y: Output-shaft angles (already divided by the gear ratio), (T,) or (T, J).
        h: Steps: scalar or length-T (``h[k] = t_k - t_{k-1}``, ``h[0]`` unused),
            or (T, J) per joint.
        params: Parameters; the paper's eq. 32 when None.

    Returns:
        Estimate with arrays shaped like ``y``.
    """
    samples = np.asarray(y, dtype=np.float64)
    n_joints = 1 if samples.ndim == 1 else samples.shape[1]
    estimator = Cascade(params or CascadeParams.paper(), n_joints)
    return estimator.run(samples, h)
