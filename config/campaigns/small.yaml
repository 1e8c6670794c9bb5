# The small campaign of `scripts/run --full`: A, B, C x 5 paper-like robots on the contact
# plant, the paper walk (15 trials; the report's "Robustness campaign" section).
campaign: small-paper-like
plants: [contact]
controllers: [A, B, C]
imperfections: [paper-like]
seeds: 5
base_seed: 1
trajectories: [paper]
