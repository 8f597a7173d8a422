name: two_towers
bounds: {min: [0, 0, 0], max: [60, 30, 20]}
start: [2, 15, 5]
goal: [58, 15, 5]
formation:
  positions: [[2, 15, 5], [0, 17, 5], [0, 13, 5]]      # U1 (the lead UAV) first
  offsets:   [[0, 0, 0], [-2, 2, 0], [-2, -2, 0]]     # relative to U1
static:
  - {type: box, center: [30, 10, 10], size: [8, 8, 20], yaw: 0.3}   # size = full edges, m
  - {type: cylinder, center: [30, 24, 6], radius: 2, height: 12}
  - {type: mesh, path: meshes/block.obj, scale: [1, 1, 1], position: [45, 5, 0]}
dynamic:
  - {type: cylinder, center: [40, 35, 10], radius: 3, height: 20, velocity: [0, -0.4, 0]}
  - {type: box, center: [20, 5, 4], size: [2, 2, 2], velocity: [0, 1, 0], motion: bounce}
