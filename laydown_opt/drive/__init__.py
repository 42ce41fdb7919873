"""From a plan to drive commands.

* :mod:`.profile`: :class:`MotorProfile` (control-rate samples, CSV with metadata) and
  :func:`read_profile_csv`.
* :mod:`.smoothing`: ruckig turns a plan into jerk-limited commands; pre-positioning.
* :mod:`.stops`: time-optimal emergency stops from any state (used by the verifier, so it
  imports nothing of the smoother).
"""
