# broken: a number written as text, and a list where a mapping belongs
name: wrong_type
layout: ../../layouts/paper_cell.yaml
parts: [../../parts/block.yaml]
margin_mm: "3"
feed:
  sequence:
    - {part: block}
sort:
  - [block, pallet_A]
