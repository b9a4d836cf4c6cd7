# layouts/paper_cell.yaml — the paper's cell: a centrally mounted 62 cm x 15 cm aluminium arm
name: paper_cell
gravity_mps2: 9.81
arm:
  plate: {length_mm: 620, width_mm: 150, thickness_mm: 6, density_kgpm3: 2700}   # thickness assumed: the paper does not state it
  pivot_offset_mm: 0            # pivot position along the plate from its centre (0 = centrally mounted)
  extra_inertia_kgm2: 0.0       # rotor/gear inertia reflected to the joint (assumed 0: not stated)
  theta_min_deg: -90
  theta_max_deg: 90
  theta_dot_max_deg_s: 720      # 4π rad/s
  torque:
    peak_Nm: 18
    speed_curve: [[0.0, 1.0], [1.0, 0.7]]   # points (fraction of θ̇_max, fraction of peak torque); must start at 0 and end at 1 (shape assumed)
  viscous_friction_Nms: 0.05    # assumed: not stated in the paper
  thrower_plate: {thickness_mm: 4, radius_min_mm: 100, radius_max_mm: 300}   # the thin plate under the part; sets the throwing radius (thickness assumed)
  stoppers: {height_mm: 2}
