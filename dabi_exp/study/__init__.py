"""A study's analysis and its evidence, beside the Table II report it stands on.

The table app (:mod:`dabi_exp.report`) renders whatever runs it is given; a study fixes in its plan
which contrasts it makes, how many seeds that takes and what it keeps. Those pieces live here, used
by ``scripts/`` (``study_verdict.py``, ``power_analysis.py``, ``torque_ablation.py``,
``run_study.py``), never by the report:

- :mod:`.seed_contrast`: one planned contrast of two arms paired by training seed, with its decision
  (better / worse / equivalent within a margin / not resolved);
- :mod:`.study_verdict`: the second study's primary family of such contrasts, Holm-adjusted, and the
  secondary Cochran–Mantel–Haenszel check stratified by seed (docs/results/study/PLAN.md);
- :mod:`.contrast_plot`: that family as a picture (the verdict's ``--plot``);
- :mod:`.power`: how many seeds a paired study needs, simulating its two-level noise;
- :mod:`.archive`: a sweep's small records copied out (and restored) so the tables re-make from
  the archive alone.

Layering: this package imports :mod:`dabi_exp.report` (statistics, run discovery), never the reverse.
"""
