# broken: the step's mated pose shows the other face of the H: a planar throw cannot turn it over
name: turned_over
layout: ../../layouts/paper_cell.yaml
parts: [../../parts/h_part.yaml]
assemble:
  - name: h_on_t
    part: h_part
    onto: inverted_t
    at: {x_mm: 0, y_mm: 23.5, down: -z, along: -x}
