# COMAN sagittal model and series-elastic actuator parameters.
# Every vector is per drive, in the robot's drive order (= `robot.joints`), which is the
# column order of the paper's Tables 6-8: LA LK LH RH RK RA.
# Values are referred to the link side.  Sources: docs/parameters.md.

robot:
  urdf: ../models/coman_sagittal.urdf   # relative to this file
  gravity: 9.81                          # m/s^2
  joints: [l_ankle_pitch, l_knee_pitch, l_hip_pitch, r_hip_pitch, r_knee_pitch, r_ankle_pitch]
  upper_body: upper_body
  left:  {foot: l_foot, sole: l_sole, ft_sensor: l_ft_sensor}
  right: {foot: r_foot, sole: r_sole, ft_sensor: r_ft_sensor}

sea:
  # P: passive joint stiffness, 415 Nm/rad spring in series with the 8400 Nm/rad gearbox
  #    (HDallali/CoManRobotranSimulator RBE1211_CSD17_CoMan_drive.m).
  stiffness_P: [395.46, 395.46, 395.46, 395.46, 395.46, 395.46]          # Nm/rad
  # J: motor + gear inertia through the 100:1 Harmonic Drive, (5.4e-6 + 8.47e-6) * 100^2.
  motor_inertia_J: [0.1387, 0.1387, 0.1387, 0.1387, 0.1387, 0.1387]      # kg m^2
  # D: motor damping including back-EMF, 100^2 * (1.9958e-5 + Kt*Kb/R).
  motor_damping_D: [25.52, 25.52, 25.52, 25.52, 25.52, 25.52]            # Nm s/rad
  # N: link friction, paper Table 3 (ankle 1.2, knee 0.2, hip 1.1).
  link_friction_N: [1.2, 0.2, 1.1, 1.1, 0.2, 1.2]                        # Nm s/rad
  # K_VT: voltage-to-torque gain, 100 * Kt / R = 100 * 0.041 / 0.664.
  voltage_to_torque_KVT: [6.175, 6.175, 6.175, 6.175, 6.175, 6.175]      # Nm/V
  voltage_limit: 24.0                                                    # V (paper 5.2)

# Named alternatives; select one with `damping_variant` (or --damping-variant on the CLI).
# "paper-table-3" takes Table 3's printed motor damping, which equals J (a slip, see
# docs/model.md); it is kept so its effect on the criteria and bandwidths can be reported.
damping_variant: default
variants:
  default: {}
  paper-table-3:
    motor_damping_D: [0.1387, 0.1387, 0.1387, 0.1387, 0.1387, 0.1387]    # Nm s/rad
