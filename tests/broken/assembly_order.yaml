# broken: a step mates onto a later one, and the feed does not bring the parts the steps need
name: assembly_order
layout: ../../layouts/paper_cell.yaml
parts: [../../parts/h_part.yaml, ../../parts/t_part.yaml]
feed:
  sequence:
    - {part: t_part}
    - {part: t_part}
assemble:
  - name: first
    part: h_part
    onto: second
    at: {y_mm: 23.5, down: -z, along: +x}
  - name: second
    part: t_part
    onto: inverted_tt
    at: {y_mm: 23.5, down: -z, along: +x}
