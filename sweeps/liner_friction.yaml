# sweeps/liner_friction.yaml — `cell sweep tasks/sort_three.yaml --samples 60 --ranges sweeps/liner_friction.yaml`
# The default ranges, but the nests' liner friction drawn from 0.8x the layout's value (0.64) up: below 0.76
# the block in pallet_A creeps out of its nest during the next throw, and the sweep names landing_friction_factor.
ranges:
  landing_friction_factor: {low: 0.8, high: 1.25}
