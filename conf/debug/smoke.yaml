# @package _global_
# CI-sized runs of the real pipeline.
horizon_ms: 40960
