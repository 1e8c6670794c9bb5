# LQR weights for controller B (PPDD), paper eq. (20): J = int x'Qx + u'Ru dt with
# x = [q; theta; qdot; thetadot] (link coordinates of the phase model, then the six drives)
# and u the drive voltages.  Diagonal weights; a scalar applies to every entry, a list gives
# one per joint (Q_q, Q_qdot: n entries, model order) or per drive (Q_theta, Q_thetadot, R).
# Units: Q_q, Q_theta in 1/rad^2, Q_qdot, Q_thetadot in s^2/rad^2, R in 1/V^2.
# Q_q came from `coman tune --fit-table7` (per-joint weights pushed towards Table 7's
# bandwidths while the linearised 0.3 rad step stays under 23 V); docs/controllers.md.
DS:
  Q_q: [4009, 3037, 12269]            # ankle, knee, hip
  Q_theta: 1.0
  Q_qdot: 1.0
  Q_thetadot: 0.01
  R: 1.0
RSS:
  Q_q: [6374, 5224, 2054, 1941, 3910, 4996]   # support ankle, knee, hip, swing hip, knee, ankle
  Q_theta: 1.0
  Q_qdot: 1.0
  Q_thetadot: 0.01
  R: 1.0
LSS: mirror   # LSS gains are mirrored from RSS (paper 5.2); no weights needed
