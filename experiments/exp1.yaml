# Experiment 1 of the paper (docs/DESIGN.md §9): generalisation against regularisation, λ = 0, 0.5 and
# 0.99, with the optimal user and 5 training tasks. `orchestrator experiment --preset exp1` runs
# this file (the binary embeds it); `--config experiments/exp1.yaml` runs the same.
name: exp1
title: "generalisation: λ = 0, 0.5, 0.99 (optimal user, 5 training tasks)"
trials: 24
# Options of `orchestrator run` shared by every arm (a flag given on the command line wins).
options:
  train: 5
  method: dual
  user: optimal
# Each arm's own options win over both.
arms:
  - name: lambda0
    options: { lambda: 0 }
    paper: { text: "train 0.09", train: 0.09 }
  - name: lambda0.5
    options: { lambda: 0.5 }
    paper: { text: "train 0.01", train: 0.01 }
  - name: lambda0.99
    options: { lambda: 0.99 }
    paper: { text: "worse than λ = 0.5 on both" }
