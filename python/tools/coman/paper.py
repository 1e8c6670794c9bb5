"""Numbers printed in the paper (Spyrakos-Papastavridis et al., JMR 2018), for side-by-side
tables.  Table 4 as printed is flattened; the reading below follows docs/parameters.md."""

TOTAL_MASS_KG = 17.28          # Section 5

TABLE4 = {                     # stability criteria
    "DS": {"alpha": 68.0360, "lambda_min_T": 128.400, "lambda_min_gamma": 1.0540},
    "SS": {"alpha": 51.2735, "lambda_min_T": 74.6880, "lambda_min_gamma": 0.5931},
}

# Gains implied by Table 4 (docs/parameters.md): per-joint T blocks reach the printed
# lambda_min(T) for these motor position gains.
IMPLIED_KM1 = {"SS": 27.0, "DS": 33.0}   # V/rad

# Section 6.1: lambda_min(gamma_LQR) of the paper's PPDD gains.
GAMMA_LQR = {"DS": 1.64e5, "SS": 1.13e5}

# Link-side bandwidths in Hz, columns LA LK LH RH RK RA (drive order).
TABLE6_PDD = {"DS": [1.86, 1.84, 3.70, 3.70, 1.84, 1.86],
              "RSS": [2.56, 2.37, 1.98, 1.77, 1.54, 1.41],
              "LSS": [1.41, 1.54, 1.77, 1.98, 2.37, 2.56]}
TABLE7_PPDD = {"DS": [1.96, 1.89, 3.72, 3.72, 1.89, 1.96],
               "RSS": [2.71, 2.58, 2.13, 1.97, 1.81, 1.66],
               "LSS": [1.66, 1.81, 1.97, 2.13, 2.58, 2.71]}
TABLE8_PD = {"DS": [1.57, 1.53, 3.41, 3.41, 1.53, 1.57],
             "RSS": [2.38, 2.09, 1.69, 1.61, 1.36, 1.27],
             "LSS": [1.27, 1.36, 1.61, 1.69, 2.09, 2.38]}
BANDWIDTH_TABLES = {"A": ("Table 6", TABLE6_PDD), "B": ("Table 7", TABLE7_PPDD),
                    "C": ("Table 8", TABLE8_PD)}

# Walking on the robot (sec. 6.2).  Table 9: average joint tracking error, rad.
TABLE9 = {"A": {"ankle": 0.0634, "knee": 0.0488, "hip": 0.0341},
          "B": {"ankle": 0.0509, "knee": 0.0414, "hip": 0.0311},
          "C": {"ankle": 0.0867, "knee": 0.0594, "hip": 0.0353}}
# Table 10: X-CoM tracking error, mm (mean, final) and mm/s (gradient).
TABLE10 = {"A": {"mean": 33.0, "final": 57.2, "gradient": 5.7},
           "B": {"mean": 26.6, "final": 40.3, "gradient": 4.0},
           "C": {"mean": 53.1, "final": 79.4, "gradient": 7.9}}
# Improvement of B's joint error over A and over C, percent (from Table 9).
B_IMPROVEMENT_PCT = {"A": {"ankle": 20, "knee": 15, "hip": 9},
                     "C": {"ankle": 41, "knee": 30, "hip": 12}}
