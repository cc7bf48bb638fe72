"""``sihd_replay``: the node's estimator over bags, with the paper's offline comparison.

Only light modules are imported before the arguments are parsed (the
estimation and bag modules load numba, numpy and rosbags): ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
from typing import Optional, Sequence

from sihd_ros.messages.names import GROUND_TRUTH
from sihd_ros.options import add_joint_options, add_topic_option
from sihd_ros.replay.methods import LABELS, METHODS, REQUIRED

#: ``sihd_ros.estimation.diop.EVALUATION_POINTS``, spelled out so that parsing
#: imports nothing heavy (a test checks they agree).
DIOP_AT = ('center', 'end')


def default_output(bag: Path) -> Path:
    """``<bag name>_sihd/`` beside the bag."""
    bag = bag.resolve()
    return bag.parent / f'{bag.stem if bag.is_file() else bag.name}_sihd'


def parse_args(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(
        prog='sihd_replay', description="Run sihd_node's estimator (SIHD-2, or the Kalman "
        'filter with estimator: kalman) over a bag, with the Diop et al. observer and '
        'backward difference, and write estimates, report and figures.')
    parser.add_argument('bags', type=Path, nargs='+', metavar='BAG',
                        help='rosbag2 directory, .mcap file or ROS 1 .bag; or a folder of '
                        'them (several bags: one output folder each, and a summary)')
    parser.add_argument('--jobs', type=int, default=1,
                        help='bags replayed at once, in worker processes (default 1)')
    parser.add_argument('--params', type=Path, default=None,
                        help="parameter YAML of sihd_node (default: the paper's values)")
    add_topic_option(parser)
    parser.add_argument('--out', type=Path, default=None,
                        help='output directory (default: <bag name>_sihd/ beside the bag; '
                        'for several bags, the folder holding one output folder per bag)')
    parser.add_argument('--force', action='store_true', help='replace an existing --out')
    add_joint_options(parser)
    parser.add_argument('--window', type=float, nargs=2, default=None,
                        metavar=('START', 'END'),
                        help='σ window, seconds from the first stamp (Table 1; default: '
                        "the paper's 29 31 when the recording covers it, else its quietest "
                        '2 s)')
    parser.add_argument('--diop-span', type=float, default=2.0, metavar='SECONDS',
                        help="Diop window as a time span (the paper's 2000 samples at 1 kHz)")
    parser.add_argument('--diop-window', type=int, default=None,
                        help='W in samples (overrides --diop-span)')
    parser.add_argument('--diop-degree', type=int, default=4, help='N')
    parser.add_argument('--diop-at', choices=DIOP_AT, default='center')
    parser.add_argument('--methods', default=','.join(METHODS),
                        help='comma-separated methods of the report, of '
                        f'{", ".join(METHODS)} (default: all; {", ".join(REQUIRED)} and the '
                        "node's estimator always run). kalman: the constant-acceleration "
                        "Kalman filter with the node's kalman.jerk_density and "
                        'kalman.angle_variance of --params')
    parser.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    parser.add_argument('--csv', action='store_true', help='also write estimates.csv')
    return parser.parse_args(argv)


def run(args: argparse.Namespace) -> Path:
    """Replay ``args.bag`` and write every output; returns the output directory."""
    from concurrent.futures import ThreadPoolExecutor

    from sihd_ros.bags.selection import read_joint_states
    from sihd_ros.bags.writer import bag_writer
    from sihd_ros.estimator import WinchEstimator
    from sihd_ros.options import setting_overrides
    from sihd_ros.output import atomic_output
    from sihd_ros.progress import progress_bar
    from sihd_ros.replay.pipeline import replay, ReplayOptions
    from sihd_ros.replay.report import build_report, markdown, table_1
    from sihd_ros.report_warnings import print_warnings, ReportWarning
    from sihd_ros.settings import load_config

    notes: list[str] = []
    config, unknown = load_config(args.params, setting_overrides(args), notes)
    for note in notes:
        print(f'sihd_replay: warning: {note}', file=sys.stderr)
    for name in unknown:
        print(f'sihd_replay: warning: {args.params}: {name} is not a sihd_node parameter '
              '(ignored)', file=sys.stderr)
    if args.window is not None and not args.window[0] < args.window[1]:
        raise ValueError(f'--window {args.window[0]:g} {args.window[1]:g}: start must be '
                         'before end')
    if not args.diop_span > 0:
        raise ValueError(f'--diop-span {args.diop_span:g} must be > 0')
    if args.diop_window is not None and args.diop_window < 1:
        raise ValueError(f'--diop-window {args.diop_window} must be >= 1')
    widest = args.diop_degree if args.diop_window is None else args.diop_window
    if not 1 <= args.diop_degree <= widest:
        raise ValueError(f'--diop-degree {args.diop_degree} must be in [1, --diop-window]')
    methods = tuple(m.strip() for m in args.methods.split(',') if m.strip())
    unknown_methods = sorted(set(methods) - set(METHODS))
    if unknown_methods:
        raise ValueError(f'--methods {args.methods}: unknown method(s) {unknown_methods}; '
                         f'choose from {", ".join(METHODS)}')
    options = ReplayOptions(args.window and tuple(args.window), args.diop_window,
                            args.diop_degree, args.diop_at, args.diop_span, methods)
    out = args.out or default_output(args.bag)
    with atomic_output(out, args.force) as staging, ThreadPoolExecutor(1) as beside:
        staging.mkdir()
        # numba loads the kernels from its cache (most of it setting itself up, in
        # good part without the GIL) while this thread reads the bag.
        kernels = beside.submit(WinchEstimator.warm_up, config.estimator)
        with progress_bar('reading', unit='msg') as advance:
            selection = read_joint_states(args.bag, args.topic, config, args.joints,
                                          GROUND_TRUTH, advance)
        kernels.result()
        for note in selection.notes:
            print(f'sihd_replay: {note}', file=sys.stderr)
        config, states, truth = selection.config, selection.states, selection.truth
        csv = (staging / 'estimates.csv').open('w') if args.csv else None
        try:
            with bag_writer(staging / 'estimates') as writer, progress_bar(
                    'estimating', total=states.stamps_ns.size, unit='sample') as advance:
                data = replay(states, truth, config, options, writer, csv, advance)
        finally:
            if csv is not None:
                csv.close()
        report = build_report(states, data, config, options, str(args.bag), truth is not None,
                              selection.warnings)
        (staging / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
        (staging / 'report.md').write_text(markdown(report))
        figures = []
        if not args.no_plots:
            from sihd_ros.replay.plots import all_figures
            figures = all_figures(data, staging / 'figures', truth is not None)
    print('\n'.join(table_1(report)))
    print_warnings('sihd_replay', (ReportWarning(**w) for w in report['warnings']))
    print(f'\nwrote {out}/: estimates/ (rosbag2, {data.messages_written} messages; the '
          f"node's topics: {LABELS[data.node_method]}), report.json, report.md"
          + (', estimates.csv' if args.csv else '')
          + (f', figures/ ({len(figures)} PNG)' if figures else ''))
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``sihd_replay``; returns the exit code."""
    args = parse_args(argv)
    if args.jobs < 1:
        print(f'sihd_replay: error: --jobs {args.jobs} must be >= 1', file=sys.stderr)
        return 1
    from sihd_ros.replay import batch
    if len(args.bags) == 1 and batch.is_bag(args.bags[0]):
        args.bag = args.bags[0]
        try:
            run(args)
        except batch.EXPECTED_ERRORS as error:
            print(f'sihd_replay: error: {error}', file=sys.stderr)
            return 1
        return 0
    return batch.main(args, run)


if __name__ == '__main__':
    sys.exit(main())
