# The acceptance campaign of docs/experiments.md "Campaigns": controllers A, B, C, 100 trials
# each on the contact plant, the paper walk, each trial its own paper-like robot (seeded
# imperfections, docs/sim.md) and sensor noise; the same seeds under every controller, so
# the differences are paired.   coman campaign config/campaigns/paper_like_abc.yaml --out DIR
campaign: paper-like-abc
design: grid
plants: [contact]
controllers: [A, B, C]
imperfections: [paper-like]
seeds: 100
base_seed: 1
trajectories: [paper]
pushes: [none]
feedforward: exact
