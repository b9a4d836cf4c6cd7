"""Limits on what `cell` reads: every input size cap in one place (documented in docs/input_limits.md).

A real workcell file is a few KB with a few hundred values nested four
deep; a real mesh is up to a few MB. The caps leave that one to two orders
of magnitude of room, and keep adversarial input (alias bombs, gigabyte
files, 10⁹ nests) from taking memory or minutes before it is refused.
Nothing here imports anything: the loaders, the commands and the log reader
all read their caps from this module.
"""

from __future__ import annotations

KiB, MiB = 1024, 1024 * 1024

# --- YAML files (parts, layouts, jobs)
MAX_YAML_BYTES = 256 * KiB  # the parser reads ~200 KB/s: the largest file parses in about a second
MAX_YAML_DEPTH = 32  # nesting of mappings and lists (real files: 4), counted after alias expansion
MAX_YAML_NODES = 20_000  # values, keys and items after alias expansion (real files: a few hundred)
MAX_TEXT_CHARS = 1024  # any key or text value, paths included
MAX_INT = 2**63 - 1  # whole numbers (seeds, counts), in magnitude
MAX_NUMBER = 1e9  # any number in a file, in magnitude: a billion of mm, kg, deg or N is beyond any cell
MIN_NUMBER = 1e-12  # a number other than 0 is at least this in magnitude (no denormals, no 1e-300 gravity)
MAX_COUNT = 1_000  # nests in a row, parts in a random feed
MAX_NESTS = 200  # nests in a whole layout: each is checked for reach (5 ms each)
MAX_BODIES = 100  # pallets, fixtures and obstacles of a layout: the overlap check compares every pair (1 s at 100)
MAX_ERRORS = 100  # problems listed per file; the rest are counted in one more line

# --- sizes, speeds and gravity: what a workcell can be
MAX_LENGTH_MM = 100_000.0  # every key in _mm: 100 m. The certified sweeps resolve 50 µm, so their work grows with the
#                            cell's size (a 100 m arm checks in 1.4 s, 1 km in 4 s, 10 km in minutes)
MAX_TIP_SPEED_MPS = 100.0  # theta_dot_max × radius_max: ẏ windows are searched on a 0.2 m/s grid over all the arm can
#                            throw (1000 points at 100 m/s; a baseball pitch is 45 m/s)
MIN_GRAVITY_MPS2, MAX_GRAVITY_MPS2 = 0.01, 100.0  # from a small moon to 10 g: beyond, a 2 s flight falls 0.02 mm or 200 m

# --- the simulated plant: what one trial may cost (steps per trial = its longest duration / the time step)
MAX_TRIAL_STEPS = 100_000  # ~2 s and ~40 MB a trial (22 µs and ~400 B a step); the paper cell's trials take 2,600-3,500
LONGEST_MOTION_S = 2.0  # the longest planned motion: 20 B-spline segments of at most 0.1 s (cell.plan.nlp)
LOADING_PRESS_S = 0.02  # the carrier presses the part onto the plate this long before it lets go (cell.sim.loading)
LONGEST_FLIGHT_S = 2.0  # the longest flight a plan may have (cell.model's flight_time_max)
IDEAL_LANDING_S = 0.1  # what an ideal capture simulates after the flight (cell.run.orchestrate's IDEAL_SETTLE_S)
MAX_SOLVER_ITERATIONS = 1_000  # contact solver iterations per step (PyBullet's default: 50; each one costs per step)

# --- meshes
MAX_MESH_BYTES = 32 * MiB  # an ASCII STL of MAX_MESH_FACES triangles is ~25 MB
MAX_MESH_FACES = 100_000  # triangles; loading, the closed-volume check and the hull take ~0.6 s at this size
MAX_MESH_VERTICES = 3 * MAX_MESH_FACES  # as many as three per face: every triangle with vertices of its own
MIN_MESH_EXTENT_M = 1e-4  # a part is at least 0.1 mm across along each of its axes (no slivers of 1e-300 m)
MESH_FORMATS = ("obj", "stl", "ply", "off", "glb")  # self-contained formats: no file a mesh could pull in from elsewhere
MAX_DECOMPOSED_FACES = 5_000  # a concave mesh with slanted faces goes to CoACD: ~15 s at 800 faces, ~80 s at 4,800 (busy)

# --- command-line values
MAX_ARGUMENT = 1e6  # any real number on the command line, in magnitude (goals in m, deg, m/s; tolerances)
MAX_STARTS = 1_000  # `cell plan --starts`
MAX_TRIALS = 1_000  # `cell throw --trials`
MAX_SEED = 2**63 - 1  # seeds: 0 .. MAX_SEED (numpy's generators take no negative seed)
MAX_SAMPLES = 100_000  # `cell sweep --samples`: a sample is a whole run (~2 s); 100 000 are ~55 worker-hours
MAX_IN_FLIGHT_PER_WORKER = 4  # samples handed to the cluster ahead of its results: memory bounded by workers, not samples
SCHEDULER_CONNECT_S = 10.0  # `--scheduler`: the longest wait for a scheduler to answer
SCHEDULER_WORKERS_S = 60.0  # ... and for its first worker

# --- run logs (`cell inspect`, `cell report`)
MAX_LOG_CHUNK_BYTES = 256 * MiB  # one chunk decompressed (`cell run` writes 1 MiB chunks): no decompression bombs
MAX_REPORT_PANELS = 20  # parts drawn in report's arm.png (beyond that the figure outgrows what matplotlib can save)
