# broken: the mesh file does not exist
name: lost
mass_kg: 0.029
mesh: {file: meshes/lost.obj, units: mm}
resting_poses:
  - {name: flat, down: -z, outward: +x}
