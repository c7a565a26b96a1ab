"""The reactive block: target reaching, obstacle avoidance and command fusion (§2.2-2.5)."""
