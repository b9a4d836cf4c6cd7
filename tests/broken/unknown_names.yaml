# broken: a pallet and a pose that do not exist
name: unknown_names
layout: ../../layouts/paper_cell.yaml
parts: [../../parts/block.yaml]
feed:
  sequence:
    - {part: block, pose: flta}
sort:
  - {part: block, pallet: palet_B}
