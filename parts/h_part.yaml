# parts/h_part.yaml — the H of the paper's assembly video (Fig. 11): two legs and a crossbar, in hardwood
# The letter lies in the part's x–z plane (legs along z) and is 20 mm thick along y. Its two gaps are 26 mm wide
# and 19 mm deep: the 18 mm stem of a T (parts/t_part.yaml) slides into either with 4 mm to spare on each side,
# the fit a thrown part needs — it still spins at the arm's release speed (8–11 rad/s) while it slides in.
name: h_part
density_kgpm3: 700             # hardwood; the mass follows from the volume (30.2 cm³ → 21 g)
shape:
  h: {width_mm: 50, height_mm: 50, thickness_mm: 20, leg_mm: 12, bar_mm: 12}
resting_poses:
  - name: upright              # standing on both legs: the letter reads as written while the part rides on the arm
    down: -z
    outward: +x
