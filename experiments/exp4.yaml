# Experiment 4 (the project's own, not the paper's): users who are not perfect × the paper's hard update
# and the soft one (a slack per correction, penalty C = 1), in exp2's setting (λ = 0.5, 10
# training tasks, the dual solver), a sweep of C for the mistaken user with p = 0.2, and the
# adaptive per-correction confidence (`--slack C --confidence adaptive`).
# `orchestrator experiment --preset exp4` runs this file. The `paper` column holds the final
# medians (train / test) of our independent Python reference where it has them.
name: exp4
title: "users who are not perfect × hard / slack (C = 1) update, and a C sweep for mistaken p = 0.2 (λ = 0.5, 10 training tasks)"
trials: 24
options:
  method: dual
  lambda: 0.5
  train: 10
arms:
  - name: optimal_hard
    options: { user: optimal }
    paper: { text: "ref 0.021 / 0.073", train: 0.021, test: 0.073 }
  - name: optimal_C1
    options: { user: optimal, slack: 1 }
  - name: partial_hard
    options: { user: partial }
    paper: { text: "ref 0.052 / 0.094", train: 0.052, test: 0.094 }
  - name: partial_C1
    options: { user: partial, slack: 1 }
  - name: boltz1_hard
    options: { user: boltzmann, beta: 1 }
  - name: boltz1_C1
    options: { user: boltzmann, beta: 1, slack: 1 }
  - name: boltz5_hard
    options: { user: boltzmann, beta: 5 }
  - name: boltz5_C1
    options: { user: boltzmann, beta: 5, slack: 1 }
  - name: boltz20_hard
    options: { user: boltzmann, beta: 20 }
  - name: boltz20_C1
    options: { user: boltzmann, beta: 20, slack: 1 }
  - name: mist0.1_hard
    options: { user: mistaken, p: 0.1 }
  - name: mist0.1_C1
    options: { user: mistaken, p: 0.1, slack: 1 }
  - name: mist0.2_hard
    options: { user: mistaken, p: 0.2 }
    paper: { text: "ref 0.038 / 0.085", train: 0.038, test: 0.085 }
  - name: mist0.2_C1
    options: { user: mistaken, p: 0.2, slack: 1 }
    paper: { text: "ref 0.038 / 0.085", train: 0.038, test: 0.085 }
  # The sweep of C for mistaken p = 0.2.
  - name: mist0.2_C0.03
    options: { user: mistaken, p: 0.2, slack: 0.03 }
  - name: mist0.2_C0.1
    options: { user: mistaken, p: 0.2, slack: 0.1 }
    paper: { text: "ref 0.058 / 0.075", train: 0.058, test: 0.075 }
  - name: mist0.2_C0.3
    options: { user: mistaken, p: 0.2, slack: 0.3 }
  - name: mist0.2_C3
    options: { user: mistaken, p: 0.2, slack: 3 }
  - name: mist0.2_C10
    options: { user: mistaken, p: 0.2, slack: 10 }
    paper: { text: "ref as hard" }
  # The adaptive per-correction confidence: a penalty C_k <= C per correction, learned from
  # how consistent it is with the others (`--confidence adaptive`).
  - name: optimal_adaptive_C1
    options: { user: optimal, slack: 1, confidence: adaptive }
  - name: partial_adaptive_C1
    options: { user: partial, slack: 1, confidence: adaptive }
  - name: boltz5_adaptive_C1
    options: { user: boltzmann, beta: 5, slack: 1, confidence: adaptive }
  - name: mist0.1_adaptive_C1
    options: { user: mistaken, p: 0.1, slack: 1, confidence: adaptive }
  - name: mist0.2_adaptive_C1
    options: { user: mistaken, p: 0.2, slack: 1, confidence: adaptive }
  - name: mist0.2_adaptive_C3
    options: { user: mistaken, p: 0.2, slack: 3, confidence: adaptive }
