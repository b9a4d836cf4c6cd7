# broken: a nest no throw can reach
name: unreachable_nest
arm:
  plate: {length_mm: 620, width_mm: 150, thickness_mm: 6, density_kgpm3: 2700}
  theta_min_deg: -90
  theta_max_deg: 90
  theta_dot_max_deg_s: 720
  torque: {peak_Nm: 18, speed_curve: [[0.0, 1.0], [1.0, 0.7]]}
  thrower_plate: {thickness_mm: 4, radius_min_mm: 100, radius_max_mm: 300}
  stoppers: {height_mm: 2}
pallets:
  - name: far
    pose: {x_mm: -1500, y_mm: 2500, angle_deg: 0}
    nests:
      count: 1
      pocket: {width_mm: 48, depth_mm: 10}
      holds: {down: +x, along: +z}
