# c = beta c_p + (1 - beta) c_o, Eq. 10 (hybridnav.control.fusion.WeightedFusion).
# beta = 1 while the only avoider is `none`: any lower value would just slow target reaching.
name: weighted
beta: 1.0
