"""Motion along a path: Cartesian paths and accuracy points (:mod:`.paths`), IK along a path
per branch (:mod:`.tracking`), joint interpolation (:mod:`.interpolation`), time-optimal timing
under torque limits (:mod:`.timing`, :mod:`.limits`) and jerk-limited PTP moves (:mod:`.ptp`), and
dense verification of the result (:mod:`.verify`)."""
