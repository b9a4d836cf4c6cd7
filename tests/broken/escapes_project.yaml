# broken: the layout path leaves the project folder
name: escapes_project
layout: ../../../etc/cell_layout.yaml
parts: [../../parts/block.yaml]
feed:
  sequence:
    - {part: block}
sort:
  - {part: block, pallet: pallet_A}
