# broken: a pallet inside the disc the arm's plate sweeps
name: pallet_on_arm
arm:
  plate: {length_mm: 620, width_mm: 150, thickness_mm: 6, density_kgpm3: 2700}
  theta_min_deg: -90
  theta_max_deg: 90
  theta_dot_max_deg_s: 720
  torque: {peak_Nm: 18, speed_curve: [[0.0, 1.0], [1.0, 0.7]]}
  thrower_plate: {thickness_mm: 4, radius_min_mm: 100, radius_max_mm: 300}
  stoppers: {height_mm: 2}
pallets:
  - name: tray
    pose: {x_mm: -150, y_mm: 200, angle_deg: -45}
    nests:
      count: 1
      pocket: {width_mm: 48, depth_mm: 10}
      holds: {down: +x, along: +z}
