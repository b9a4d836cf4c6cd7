# tasks/sort_mixed.yaml — sorting a mixed feed: blocks, nuts and wedges arrive in a seeded random order and each goes
# to a nest of its own kind in the pallet array of layouts/mixed_cell.yaml. Every throw comes down as steeply as the arm
# can throw it (ydot: vertical), into a pocket that opens upward.
name: sort_mixed
layout: ../layouts/mixed_cell.yaml
parts: [../parts/block.yaml, ../parts/hex_nut.yaml, ../parts/wedge.yaml]
margin_mm: 3
feed:
  random:
    seed: 5                     # numpy's default generator: this seed brings two of each (wedge, wedge, nut, block, block, nut)
    count: 6
    mix:
      - {part: block, pose: flat}
      - {part: hex_nut, pose: flat}
      - {part: wedge, pose: flat}
sort:
  - {part: block, pallet: pallet_blocks, ydot: vertical}
  - {part: hex_nut, pallet: pallet_nuts, ydot: vertical}
  - {part: wedge, pallet: pallet_wedges, ydot: vertical}
