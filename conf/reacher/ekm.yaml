# The Extended Kohonen Map target reacher (hybridnav.control.ekm.EKMReacher, §2.2-2.3): every
# field of hybridnav.control.ekm.EkmSettings, at its default (a test holds them equal).
# Each departure from the paper is a named option; the paper's own setting is in the comment.
# A trained map comes from model= (hnav run) and runs with its own settings.
name: ekm
init_seed: 0                        # seeds an untrained map's random initial outputs (runtime.learn)
mapping: indirect                   # indirect (M_i, Eq. 5) | direct (c_i, the baseline)
rows: 15                            # lattice 15 x 15 (§3.1)
cols: 15
gamma_alpha: 1.0                    # Eq. 3 weights [1/rad^2]
gamma_d: 1000.0                     # [1/m^2]
direction_band_rad: null            # Eq. 4's A(alpha); paper (strict): 0; null: plain Eq. 3
fallback: bearing                   # Eq. 5 beyond c*; paper: paper (M_k w_k) | scale | bearing
angle_branch: wrapped               # wrapped: alpha as sensed (the paper); neuron: on each neuron's branch
eta_initial: 0.5                    # learning rate of Eqs. 6 and 8, annealed to eta_final
eta_final: 0.02
sigma_initial: 3.0                  # neighbourhood width G [lattice units], annealed
sigma_final: 1.0
anneal_steps: 80000                 # over the first 80 % of training
schedule: exponential               # paper: constant (eta, sigma at their initial values)
matrix_step: normalised             # Eq. 8 divided by |v|^2 + epsilon; paper: gradient
normalise_epsilon: 0.001
init_max_distance_m: 0.16           # initial weights: a regular grid over alpha, d in [0, this]
init_matrix_scale: 0.05             # initial M_i entries uniform in +- this
exploration_initial_mps: 0.0        # training-time command noise [m/s], annealed like eta; paper: 0
exploration_final_mps: 0.0
reversal: mirror                    # a target behind: the mirror of the move in front, negated; paper: none
mirror_min_distance_m: 0.02         # ... for targets behind at least this far; closer ones are left to the map
mirror_max_distance_m: 0.1          # ... and at most this far in navigation, which turns to drive forward beyond
                                    #     (two IR sensors look back); train.yaml: null (open space, reverse all the way)
mirror_learning_after_updates: 20000   # moves behind learned as mirror images from this update on (from 0: some trials collapse)
max_wheel_speed_mps: ${robot.max_wheel_speed_mps}   # c*
