"""``sihd_tune``: SIHD-2 parameters tuned on recordings, with a Kalman baseline.

One module, one thing, from the bottom up:

* :mod:`~sihd_ros.tune.choices`: the options (light, for ``--help``);
* :mod:`~sihd_ros.tune.rules`, :mod:`~sihd_ros.tune.reference`,
  :mod:`~sihd_ros.tune.noise`, :mod:`~sihd_ros.tune.usability`,
  :mod:`~sihd_ros.tune.recording`: the scoring rules, the reference of each
  kind, the noise measures, which joints can be scored, recordings decoded once;
* :mod:`~sihd_ros.tune.objectives`: one trial's figures;
* :mod:`~sihd_ros.tune.space`, :mod:`~sihd_ros.tune.trial`,
  :mod:`~sihd_ros.tune.storage`, :mod:`~sihd_ros.tune.workers`,
  :mod:`~sihd_ros.tune.points`: the search space, the trial, where studies
  live, the processes that run them, finished trials and their Pareto front;
* :mod:`~sihd_ros.tune.choose`: every choice (reference, set, held-out
  verdict, estimator); :mod:`~sihd_ros.tune.judgement`: what was judged;
* :mod:`~sihd_ros.tune.compare`, :mod:`~sihd_ros.tune.report`,
  :mod:`~sihd_ros.tune.markdown`, :mod:`~sihd_ros.tune.tuned_yaml`,
  :mod:`~sihd_ros.tune.plots`: the methods compared per bag, the typed report
  and its Markdown, ``tuned.yaml``, the figures;
* :mod:`~sihd_ros.tune.session`: :func:`~sihd_ros.tune.session.tune`, the
  library call; :mod:`~sihd_ros.tune.cli`: ``sihd_tune``.
"""
