# A CI-sized suite: the first 10 worlds of floorplans.yaml, the same worlds (same name and seed).
# Keys left out take their defaults, which are floorplans.yaml's values.
count: 10
