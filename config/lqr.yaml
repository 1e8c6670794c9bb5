# LQR weights for controller B (PPDD), paper eq. (20): J = int x'Qx + u'Ru dt with
# x = [q; theta; qdot; thetadot] (link coordinates of the phase model, then the six drives)
# and u the drive voltages.  Diagonal weights; a scalar applies to every entry, a list gives
# one per joint (Q_q, Q_qdot: n entries, model order) or per drive (Q_theta, Q_thetadot, R).
# Units: Q_q, Q_theta in 1/rad^2, Q_qdot, Q_thetadot in s^2/rad^2, R in 1/V^2.
# Q_q and Q_qdot came from `coman tune --fit-table7` (default --method truncate, --posture-range
# walk, --posture-margin 1.5): per-joint weights Q_q pushed towards Table 7's bandwidths with the
# paper's decentralisation by truncation, each joint's weight lowered where the linearised
# 0.3 rad verification step would need more than 24 V (it names those joints and voltages),
# for each Q_qdot of lqr_tuning.QQDOT_GRID in turn; the first Q_qdot whose set keeps the closed
# loop's max Re(eig) <= -1.5 1/s over the walk's posture range (posture_range.py) is kept
# (RSS: Q_qdot 1 and 1.5 are unstable off the stance, 2 reaches -0.45 1/s, 2.5 -1.04, 3 -1.55);
# docs/controllers.md.
DS:
  Q_q: [40000, 47020, 62100]          # ankle, knee, hip
  Q_theta: 1.0
  Q_qdot: 1.0
  Q_thetadot: 0.01
  R: 1.0
RSS:
  Q_q: [9107, 10244, 3281, 3593, 7144, 6358]   # support ankle, knee, hip, swing hip, knee, ankle
  Q_theta: 1.0
  Q_qdot: 3.0
  Q_thetadot: 0.01
  R: 1.0
LSS: mirror   # LSS gains are mirrored from RSS (paper 5.2); no weights needed
