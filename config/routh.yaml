# Routh-Hurwitz tuning targets of controllers A (PDD) and C (PD), `coman tune --controller A|C`
# (python/tools/coman/routh_tuning.py, docs/controllers.md).  Per phase and controller:
#   bandwidth_hz: link-side -3 dB target per joint, in the phase model's order (DS: ankle,
#                 knee, hip; RSS: support ankle, knee, hip, swing hip, knee, ankle), or
#                 `paper` for the paper's Table 6 (A) / Table 8 (C)
#   zeta: damping ratio of each joint's dominant closed-loop pole pair (a number or one per joint)
# LSS is the mirror of RSS (paper section 5.2).
DS:
  A: {bandwidth_hz: paper, zeta: 0.7}
  C: {bandwidth_hz: paper, zeta: 0.7}
RSS:
  A: {bandwidth_hz: paper, zeta: 0.7}
  C: {bandwidth_hz: paper, zeta: 0.7}
