# Experiment 5 (the project's own, not the paper's): active selection of the presented task. Every rule
# of `--select`, on the training tasks and on a pool of 40 tasks of the robot's own choosing, for
# the optimal and the uniform user, in exp2's QP setting (λ = 0.5, 10 training tasks).
# `orchestrator experiment --preset exp5` runs this file; arms `<user>-<rule>[-pool]`.
name: exp5
title: "active selection: each --select rule, with and without a pool of 40 (λ = 0.5, 10 training tasks)"
trials: 24
options:
  method: dual
  lambda: 0.5
  train: 10
arms:
  - name: optimal-random
    options: { user: optimal, select: random }
  - name: optimal-random-pool
    options: { user: optimal, select: random, query-pool: 40 }
  - name: optimal-round-robin
    options: { user: optimal, select: round-robin }
  - name: optimal-round-robin-pool
    options: { user: optimal, select: round-robin, query-pool: 40 }
  - name: optimal-disagreement
    options: { user: optimal, select: disagreement }
  - name: optimal-disagreement-pool
    options: { user: optimal, select: disagreement, query-pool: 40 }
  - name: optimal-max-regret
    options: { user: optimal, select: max-regret }
  - name: optimal-max-regret-pool
    options: { user: optimal, select: max-regret, query-pool: 40 }
  - name: optimal-coverage
    options: { user: optimal, select: coverage }
  - name: optimal-coverage-pool
    options: { user: optimal, select: coverage, query-pool: 40 }
  - name: optimal-oracle
    options: { user: optimal, select: oracle }
  - name: optimal-oracle-pool
    options: { user: optimal, select: oracle, query-pool: 40 }
  - name: uniform-random
    options: { user: uniform, select: random }
  - name: uniform-random-pool
    options: { user: uniform, select: random, query-pool: 40 }
  - name: uniform-round-robin
    options: { user: uniform, select: round-robin }
  - name: uniform-round-robin-pool
    options: { user: uniform, select: round-robin, query-pool: 40 }
  - name: uniform-disagreement
    options: { user: uniform, select: disagreement }
  - name: uniform-disagreement-pool
    options: { user: uniform, select: disagreement, query-pool: 40 }
  - name: uniform-max-regret
    options: { user: uniform, select: max-regret }
  - name: uniform-max-regret-pool
    options: { user: uniform, select: max-regret, query-pool: 40 }
  - name: uniform-coverage
    options: { user: uniform, select: coverage }
  - name: uniform-coverage-pool
    options: { user: uniform, select: coverage, query-pool: 40 }
  - name: uniform-oracle
    options: { user: uniform, select: oracle }
  - name: uniform-oracle-pool
    options: { user: uniform, select: oracle, query-pool: 40 }
