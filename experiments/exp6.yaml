# Experiment 6 (the project's own, not the paper's): weight updates from the first correction.
# The paper's QP, the naive update (eq. 13) and the QP on motion weights tied by turn direction
# (`--motion-weights per-direction`, docs/UPDATES.md), each hard and, where it solves a QP, soft
# (`--slack 1`), for the optimal, the uniform and the mistaken (p = 0.2) user, in exp2's
# setting (λ = 0.5, 10 training tasks). `orchestrator experiment --preset exp6` runs this file
# on campus; `--map FILE --downsample N` runs it on another map.
name: exp6
title: "updates from the first correction: the paper's QP, naive, motion weights per direction, × user (λ = 0.5, 10 training tasks)"
trials: 24
options:
  train: 10
  lambda: 0.5
arms:
  - name: qp
    options: { method: dual }
  - name: naive
    options: { method: naive }
  - name: per-direction
    options: { method: dual, motion-weights: per-direction }
  - name: qp-slack
    options: { method: dual, slack: 1 }
  - name: per-direction-slack
    options: { method: dual, motion-weights: per-direction, slack: 1 }
sweep:
  user: [optimal, uniform, mistaken]
