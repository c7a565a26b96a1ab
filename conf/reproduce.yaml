# hnav reproduce: the paper's Section 3 in one command; writes out_dir/REPORT.md, metrics.json
# and Figs. 4-9 (PNG and PDF). Every key below is an override, e.g. hnav reproduce seed=1.
scale: paper            # a conf/protocol option: paper = §3.1 in full (5 trials x 100,000 steps); smoke = a CI-sized check
seed: 0
out_dir: results/paper
scenario_sim: kinematic # the backend the scenarios run on (a conf/sim option), e.g. pybullet
train_sim: kinematic    # the backend both mappings train on (pybullet needs world open_field_large and hours)
workers: 0              # training processes per mapping and robustness processes; 0: one per core
mappings:               # Figs. 4-6: the reacher config (conf/reacher) trained for each mapping
  indirect: ekm
  direct: ekm_direct
scenarios:              # Figs. 7-9 (conf/experiment), driven by the trained indirect map
  - fig7_static_obstacle
  - fig8_moving_obstacle
  - fig9_changed_environment
robustness_seeds: 20    # beyond the paper: each scenario again over this many seeds, noise on (0: skip)
