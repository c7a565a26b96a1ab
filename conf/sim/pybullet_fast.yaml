# The faster pybullet preset: an 8 ms step and pyramid friction, about 2.7x the speed of
# sim=pybullet. Against the kinematic backend it drifts a little more on spins (docs/pybullet.md, "Parity").
defaults:
  - pybullet
  - _self_

substep_ms: 8
cone_friction: false
