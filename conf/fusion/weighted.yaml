# c = beta c_p + (1 - beta) c_o, Eq. 10 (hybridnav.control.fusion.WeightedFusion).
# 0.7: lower and c_p shrinks so far that the robot crawls into checkpoints; higher and the
# avoider is too weak to keep it off doorway edges (docs/navigation.md, "Obstacle avoidance and fusion").
name: weighted
beta: 0.7
