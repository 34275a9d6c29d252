# Experiment 2 of the paper (docs/DESIGN.md §9): the naive update (eq. 13) against the QP (eq. 11-12,
# λ = 0.5), with the optimal user and 10 training tasks. `--preset exp2` runs this file.
name: exp2
title: "naive baseline vs the QP (λ = 0.5, optimal user, 10 training tasks)"
trials: 24
options:
  train: 10
  user: optimal
arms:
  - name: naive
    options: { method: naive }
    paper: { text: "0.19 / 0.41", train: 0.19, test: 0.41 }
  - name: qp
    options: { method: dual, lambda: 0.5 }
    paper: { text: "0.06 / 0.07", train: 0.06, test: 0.07 }
