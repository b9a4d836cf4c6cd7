# tasks/sort_three.yaml — the paper's sorting demo (Fig. 10): three blocks into the three pallets.
# The first is caught at the top of its flight, the second on the way down, the third only inside a window of ẏ:
# too steep and it hits pallet_A above its path, too shallow and it hits pallet_B below it.
name: sort_three
layout: ../layouts/paper_cell.yaml
parts: [../parts/block.yaml]
margin_mm: 3                    # every flight keeps 3 mm from everything but its own pallet
feed:
  sequence:                     # arrival order on the conveyor; each part in the pose it lies in on the arm
    - {part: block, pose: flat}
    - {part: block, pose: flat}
    - {part: block, pose: flat}
sort:                           # which pallets a part may go to; the compiler picks which part goes where
  - {part: block, pallet: pallet_A, ydot: apex}
  - {part: block, pallet: pallet_B, ydot: clear}
  - {part: block, pallet: pallet_C, ydot: clear}
