"""Numbers printed in the paper (Spyrakos-Papastavridis et al., JMR 2018), for side-by-side
tables.  Table 4 as printed is flattened; the reading below follows coman-parameters.md."""

TOTAL_MASS_KG = 17.28          # Section 5

TABLE4 = {                     # stability criteria
    "DS": {"alpha": 68.0360, "lambda_min_T": 128.400, "lambda_min_gamma": 1.0540},
    "SS": {"alpha": 51.2735, "lambda_min_T": 74.6880, "lambda_min_gamma": 0.5931},
}

# Gains implied by Table 4 (coman-parameters.md): per-joint T blocks reach the printed
# lambda_min(T) for these motor position gains.
IMPLIED_KM1 = {"SS": 27.0, "DS": 33.0}   # V/rad
