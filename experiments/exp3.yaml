# Experiment 3 of the paper (docs/DESIGN.md §9): the optimal and the uniform user of Assumption 1, with the
# QP at λ = 0.5 and 10 training tasks. `--preset exp3` runs this file.
name: exp3
title: "user types: optimal vs uniform (λ = 0.5, 10 training tasks)"
trials: 24
options:
  method: dual
  lambda: 0.5
  train: 10
arms:
  - name: optimal
    options: { user: optimal }
    paper: { text: "0.01 / 0.02, 42 % at train 0", train: 0.01, test: 0.02 }
  - name: uniform
    options: { user: uniform }
    paper: { text: "0.02 / 0.03, 31 % at train 0", train: 0.02, test: 0.03 }
