# The goal as the only checkpoint, the "decapitated" architecture of §2.1 (hybridnav.plan.direct.DirectPlanner).
name: direct
