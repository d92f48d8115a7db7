# The default protocol plus an ACRONYM-style shake after the hold: 2 s of a vertical oscillation
# (3 cm, peak 0.38 m/s, 4.7 m/s^2) and a twist about the approach axis (0.075 rad, peak 0.94 rad/s)
# at 2 Hz. Success: held through the hold and the shake.
defaults:
  - default
  - _self_

shake_duration: 2.0     # s
