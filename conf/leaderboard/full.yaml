# @package _global_
# The committed leaderboard (results/compare): the protocol's 5 test trials, 10 seeds of each
# scenario world, 50 worlds of the floor-plan suite.
task_settings:
  reaching: {episodes: 5, targets: 50}
  scenarios:
    episodes: 10
    worlds: [three_rooms, three_rooms_static_obstacle, three_rooms_moving_obstacle, three_rooms_changing]
  suite: {episodes: 1, worlds: [floorplans], first: 0, count: 50}
