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
# The simulated plant (read only by cell.sim, never by the planners; the compiler reads release.brake_fraction, the
# controller's braking, to know where the arm stops after a release): how the world differs from the
# nominal model above. Every value here is a deliberate mismatch; all keys are optional (these are the defaults).
plant:
  time_step_ms: 0.5             # integrator step, at most 0.5 ms (at 1/240 s the part sinks into the stopper, thin walls tunnel)
  solver_iterations: 50
  settle_ms: 50                 # the part rests on the held arm this long before the motion starts
  tracking: {kp_Nm_per_rad: 120, kd_Nms_per_rad: 3}        # PD on the joint plus the nominal feed-forward: the arm lags
  joint_friction: {viscous_Nms: 0.12, coulomb_Nm: 0.5}     # the model knows only arm.viscous_friction_Nms
  part_error: {mass_factor: 1.05, inertia_factor: 1.10}    # the wooden block is not quite homogeneous
  contact:                      # part on the arm; friction and restitution are the pair's values
    friction: 1.2               # rubber-lined thin plate: it carries the centripetal load before release
    stopper_friction: 0.0       # the paper assumes frictionless stoppers
    restitution: 0.0
    stiffness_N_per_mm: 50      # per contact point (null: PyBullet's rigid contact)
    damping_Ns_per_m: 20
  stoppers:
    inner_clearance_mm: 0.1     # the part is put this close to the inner stopper (never 0: touching both spins it up)
    outer_clearance_mm: 2.0     # with 0.1 here (the part bearing on the outer stopper) the stopper pushes it while it
                                # rises past the 2 mm edge: its spin drops by 2-6 rad/s and the paper's goal is out of reach
    thickness_mm: 3
  release: {brake_fraction: 1.0}   # from the planned release instant the arm brakes at its torque limit until it stops
  camera: {rate_hz: 1000, noise_mm: 0.1, drop_probability: 0.05, window_start_ms: 10, window_end_ms: null,   # null: up to the planned flight time
           outlier_probability: 0, outlier_mm: 20}   # gross marker errors (e.g. 0.1: the robust fit rejects them); 0 keeps seeded runs as they were

# ---- the rest of the cell, in the throwing plane: x right, y up, origin at the pivot, angles counter-clockwise.
# The arm's plate sweeps a disc of radius 310 mm: nothing may stand in it.
conveyor:
  rate_per_min: 6               # one part every 10 s
  load_angle_deg: -30           # the arm waits pointing down-right while a carrier sets a part from the belt onto its
                                # plate (at -45° the H, its CoM 25 mm above legs 50 mm apart, would tip off the plate)
  radius_mm: 200                # where the plate waits without a throw to come (a part is set down at its throw's radius)
  end: {x_mm: 254.6, y_mm: -254.6, angle_deg: -45}   # the belt's discharge end, 360 mm from the pivot; it runs away at -45°
  buffer: 4                     # parts that may wait at the belt's end; more: the conveyor outruns the arm (an error)
  length_mm: 400
  thickness_mm: 40

# Fig. 10's three pallets, each a single pocket the block enters end first (its +x end leading).
# A pallet frame has its origin at the centre of the mouth line and its y axis out of the mouths; the pose
# below puts the held block's CoM at the goal in the comment (pocket 48 x 10 mm, 1 mm above the floor).
# The pocket holds only the block's end (its CoM is 21 mm outside the mouth): a ledge on the mouth's lower
# side (+x of these pallets, where gravity pulls the block) carries it, 2 mm clear of the block at the goal.
# Without it the simulated block tips out of every pocket (capture: physics).
pallets:
  - name: pallet_A              # the block's CoM at (0, 400) mm, φ = 150°: the paper's goal, reached at the apex
    pose: {x_mm: -18.1865, y_mm: 410.5, angle_deg: -120}
    nests:
      count: 1
      pocket: {width_mm: 48, depth_mm: 10}
      holds: {down: +x, along: +z}   # part axes: +x points into the pocket (along the nest's -y), +z along the row
      ledge: {side: +x, face_mm: 17, length_mm: 36}   # under the block's side face (15 mm off the centre line)
  - name: pallet_B              # CoM at (-300, 190) mm, φ = 205°: reached descending
    pose: {x_mm: -319.0325, y_mm: 181.125, angle_deg: -65}
    nests:
      count: 1
      pocket: {width_mm: 48, depth_mm: 10}
      holds: {down: +x, along: +z}
      ledge: {side: +x, face_mm: 17, length_mm: 36}
  - name: pallet_C              # CoM at (-480, 140) mm, φ = 225°: only between pallet_A above and pallet_B below
    pose: {x_mm: -494.8492, y_mm: 125.1508, angle_deg: -45}
    nests:
      count: 1
      pocket: {width_mm: 48, depth_mm: 10}
      holds: {down: +x, along: +z}
      ledge: {side: +x, face_mm: 17, length_mm: 36}

# Fig. 11's base: a T fixed upside down (stem up) on a pedestal, right of the arm, where throws come down steeply.
fixtures:
  - name: inverted_t
    part: ../parts/t_part.yaml
    pose: {x_mm: 420, y_mm: 0, down: +z, along: -x}   # its part frame (bounding-box centre) at (420, 0) mm, stem up
obstacles:
  - name: pedestal              # under the fixture's bar (bar bottom at y = -14.5 mm)
    size_mm: [80, 200]
    pose: {x_mm: 420, y_mm: -114.5}

# How `cell run` lands a part: physics (the plant's contacts with the landing section below; the ledges catch), or
# ideal (the paper's assumption: the part is held where it first touches its target).
capture: physics
landing:
  friction: 0.8                 # pockets, ledges and parts lined with rubber (pallet_A's pocket pulls the block out
                                # at 0.5 g against 0.87 g on its ledge: >= 0.58 holds it; at 1.2 a block can stay propped)
  restitution: 0.0
  stiffness_N_per_mm: 35        # per contact point: a soft liner (against rigid contact the parts bounce out)
  damping_Ns_per_m: 150         # over-damped: the H dropped at 3 m/s onto the T's bar does not rock off it
  position_tolerance_mm: 5      # a part comes to rest up to ~3 mm from its goal: 1 mm catch, 2 mm to the ledge
  angle_tolerance_deg: 2        # in the throwing plane
  tilt_tolerance_deg: 5         # out of it (a T dropped onto the H's legs may turn a few degrees about the vertical)
  settle_ms: 600                # simulated after the planned flight time
  rest_speed_mm_s: 5
