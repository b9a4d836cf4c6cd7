# parts/t_part.yaml — the T of the paper's assembly video (Fig. 11); the inverted-T fixture is one of these
# The letter lies in the part's x–z plane (bar on top, +z) and is 20 mm thick along y: a 50 x 12 mm bar and an
# 18 x 17 mm stem, which fits a gap of the H (parts/h_part.yaml) with 4 mm to spare on each side.
name: t_part
density_kgpm3: 700             # hardwood (18.1 cm³ → 13 g)
shape:
  t: {width_mm: 50, height_mm: 29, thickness_mm: 20, bar_mm: 12, stem_mm: 18}
resting_poses:
  - name: inverted             # lying on its bar, stem up (it would tip over standing on the stem); in flight
    down: +z                   # it turns half a revolution and arrives stem down
    outward: -x
