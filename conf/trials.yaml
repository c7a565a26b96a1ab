# What hnav train and hnav eval share: the §3.1 protocol on a simulator backend, in an
# obstacle-free world. No planner, avoider or fusion: the protocol drives c = c_p.
defaults:
  - base
  - sim: kinematic
  - robot: khepera
  - protocol: paper
  - _self_

world: open_field
seed: 0
runtime:                    # the module periods; the protocol's own rules are under protocol:
  reach_period_ms: 1024     # one training step
  avoid_period_ms: 128      # the backend is advanced in pieces of this
