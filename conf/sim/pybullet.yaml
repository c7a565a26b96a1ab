# The pybullet physics backend (hybridnav.sim.bullet.BulletBackend); needs the bullet extra:
#   pip install "hybridnav[bullet]"
# pybullet's own default step (1/240 s) does not divide the 128 ms avoidance period: 4 ms is
# the nearest step that does. Every other solver setting is pybullet's default.
# sim=pybullet_fast trades some accuracy for about 2.7x the speed.
name: pybullet
substep_ms: 4                 # physics step; must divide runtime.avoid_period_ms and reach_period_ms
solver_iterations: 50         # pybullet's default
cone_friction: true           # pybullet's default friction cone; false: the pyramid approximation
gui: false                    # true opens pybullet's window (needs a display); default headless DIRECT
wall_height_m: 0.05           # walls, bounds and closed doorways are extruded this high
obstacle_height_m: 0.05       # static and moving obstacles
sensor_height_m: 0.015        # the IR rays run this high above the ground
max_wheel_torque_nm: 0.01     # the velocity motors' torque limit per wheel
# the Khepera-like multibody (radius, wheel base and wheel radius come from robot:)
body_height_m: 0.03
ground_clearance_m: 0.002     # gap under the body disc
body_mass_kg: 0.07
wheel_mass_kg: 0.005
caster_radius_m: 0.003        # one frictionless support sphere under the front
com_offset_m: 0.005           # centre of mass ahead of the axle: the robot rests on its caster
# Coulomb friction; pybullet multiplies the two coefficients of a contact
wheel_friction: 1.0           # rubber tyre on the floor: 1.0 x ground 1.0
caster_friction: 0.0          # the caster slides freely
body_friction: 0.2            # the body's plastic against a wall: 0.2 x wall 1.0
ground_friction: 1.0
wall_friction: 1.0
