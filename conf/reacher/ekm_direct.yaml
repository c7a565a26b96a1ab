# The direct-mapping EKM baseline (§2.2: c_p = c_k), with the settings it needs to learn online:
# Eq. 4's direction priority (a 0.3 rad band) and exploration noise while training. Without
# them its outputs collapse to one command (docs/ekm.md, "What departs from the paper").
defaults:
  - ekm
  - _self_

mapping: direct
direction_band_rad: 0.3
exploration_initial_mps: 0.03
exploration_final_mps: 0.03
reversal: none                      # the baseline as the paper has it (the mirror is the indirect map's option)
