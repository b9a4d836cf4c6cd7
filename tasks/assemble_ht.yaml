# tasks/assemble_ht.yaml — the paper's assembly demo (Fig. 11): the H slotted onto the inverted T, then a T into the H.
# Both come down as steeply as the arm can throw them, so that nothing placed before is hit from the side.
name: assemble_ht
layout: ../layouts/paper_cell.yaml
parts: [../parts/h_part.yaml, ../parts/t_part.yaml]
margin_mm: 3
assemble:
  - name: h_on_t
    part: h_part
    pose: upright
    onto: inverted_t            # the fixture (a t_part stem up, its frame at its bounding-box centre)
    at: {x_mm: 0, y_mm: 23.5, down: -z, along: +x}   # the H upright over the stem: legs 1 mm above the T's bar,
    ydot: vertical                                   # 4 mm from the stem on each side, crossbar 3 mm above it
  - name: t_into_h
    part: t_part
    pose: inverted
    onto: h_on_t                # the H placed by the step before
    at: {x_mm: 0, y_mm: 23.5, down: -z, along: +x}   # the T stem down in the H's upper gap, bar 1 mm above the legs
    ydot: vertical
