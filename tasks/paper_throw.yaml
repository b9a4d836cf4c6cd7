# tasks/paper_throw.yaml — the paper's experiment (Figs. 3, 7): one wooden block to (0 m, 0.4 m, 150°) with ẏ = 0,
# caught by pallet_A, whose pocket holds it there.
name: paper_throw
layout: ../layouts/paper_cell.yaml
parts: [../parts/block.yaml]
feed:
  sequence:
    - {part: block, pose: flat}
sort:
  - {part: block, pallet: pallet_A, ydot: apex}
