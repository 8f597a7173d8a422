# paper_urban — the benchmark scene of Wang et al. (Sensors 2026), §5 and Tables 5-6.
#
# Map 150 m (x) × 60 m (y) × 20 m (z); the leader flies from (2, 30, 5) to (145, 30, 5), a
# straight-line distance of 143 m. The paper prints the features of its scene, not their
# coordinates; this layout is ours. Read from the start (x = 0) to the goal (x = 150):
#
#   A  start plaza, x 0-16: open; corner buildings at x 0-10, y 0-8 (12 m) and y 52-60 (15 m).
#   B  U-shaped trap, x 18-34, y 19-41, full height (20 m): back wall x 32-34 × y 19-41, arms
#      x 18-32 at y 19-20.5 and y 39.5-41. The opening faces the start and the straight line
#      y = 30 runs into it, so a greedy (potential-field) planner is trapped in the pocket
#      x 18-32 × y 20.5-39.5. Ways round: the south street y 12-19 (under a 14 m block at
#      y 0-12 that can be overflown above 14.8 m) or the north street y 41-48 (beside a
#      full-height block at y 48-60). Before the wall: a 6 m low annex x 38-43 × y 25-35 and
#      kiosks x 40-44 × y 2-8 (9 m) and x 39-44 × y 50-58 (12 m).
#   C  wall with windows, x 46-47, spanning y 0-60 and z 0-20 (10 boxes). Windows
#      (y range × z range): W1 y 8-12.5 × z 3-7.5 (low, south), W2 y 27.75-32.25 × z 8-12.5
#      (centre), W3 y 44-48.5 × z 9-13.5 (north). Each is 4.5 m × 4.5 m: 2.9 m × 2.9 m of
#      free space at the 0.8 m margin, so the 8 m wide V formation has to compact to pass.
#      Buildings x 51-56 at y 2-10 (16 m) and y 48-58 (11 m); a 14 m tower r 1.2 at (53.5, 37).
#   D  narrow passage, x 60-78, full height: buildings y 0-27.75 and y 32.25-54 leave the
#      gap y 27.75-32.25 (4.5 m wide, 2.9 m at the 0.8 m margin) on the centre line. The
#      alley y 54-60 along the north edge is the only alternative (about 7 m longer).
#   E  dynamic crossing plaza, x 78-101: no static obstacle. The two dynamic cylinders of
#      Table 6 (r 3 m, h 20 m) sweep along y at x = 82.8 (from y = 65, -0.325 m/s: on the
#      centre line y = 30 at t ≈ 108 s) and x = 95 (from y = -5, +0.4 m/s: at y = 30 at
#      t ≈ 88 s), so the formation leaving the passage around 90 s has to wait.
#   F  tree clusters and buildings, x 100-136: 19 trees (trunk r 0.35 m, 2-3 m tall, under
#      a crown r 2-2.5 m, 8-9 m tall, so the trees are 10-12 m tall) in three clusters,
#      T1 around (108, 29), T2 around (121, 20), T3 around (122, 40); a full-height central
#      tower x 117-126 × y 26-34; buildings x 101-113 × y 0-14 (16 m) and x 103-115 × y 46-60
#      (20 m); yawed buildings at (132, 9) (18 m, yaw 0.35) and (133, 51) (20 m, yaw -0.3);
#      a 9 m pavilion x 130-134 × y 27-33.
#   G  goal plaza, x 136-150: 10 m buildings at x 140-148, y 0-8 and y 52-60; two 10 m lamp
#      posts r 0.4 at (139, 23) and (139, 37).
#
# 73 static primitives (32 boxes, 41 cylinders), 2 dynamic cylinders. Measured (tests in
# tests/scenario/test_paper_urban.py):
#   - the straight start-goal segment is blocked (it runs into the U's back wall);
#   - free-space fraction 0.734 of the map volume, 0.649 outside the 0.8 m margin (0.25 m
#     cells);
#   - shortest path on the 1 m grid (26-connected, 0.8 m margin): 161.5 m = 1.129 × 143 m,
#     round the north side of the U, through W2 and the narrow passage, then past the
#     central tower and over the tree crowns;
#   - a path with 0.8 m clearance on every segment (the grid path at 0.8 + √3/2 m margin,
#     pulled taut by straight shortcuts): 159.4 m = 1.114 × 143 m; the paper's DASRRT* path
#     is 161.1 m = 1.127 ×;
#   - with the narrow passage closed the grid path uses the north alley: 1.176 × 143 m.
#
# Formation (Table 5): U1..U5 with the V-shape offsets relative to U1 (spacing 2 m).
name: paper_urban
bounds: {min: [0, 0, 0], max: [150, 60, 20]}
start: [2, 30, 5]
goal: [145, 30, 5]
formation:
  positions: [[2, 30, 5], [2, 32, 5], [2, 28, 5], [2, 34, 5], [2, 26, 5]]
  offsets: [[0, 0, 0], [-2, 2, 0], [-2, -2, 0], [-4, 4, 0], [-4, -4, 0]]
dynamic:
  - {type: cylinder, center: [82.8, 65, 10], radius: 3, height: 20, velocity: [0, -0.325, 0]}
  - {type: cylinder, center: [95, -5, 10], radius: 3, height: 20, velocity: [0, 0.4, 0]}
static:
  # --- A. start plaza x 0-16
  - {type: box, center: [5, 4, 6], size: [10, 8, 12]}  # corner building
  - {type: box, center: [5, 56, 7.5], size: [10, 8, 15]}  # corner building
  # --- B. U-shaped trap, opening toward the start (-x), full height
  - {type: box, center: [33, 30, 10], size: [2, 22, 20]}  # U back wall x 32-34, y 19-41
  - {type: box, center: [25, 19.75, 10], size: [14, 1.5, 20]}  # U south arm y 19-20.5
  - {type: box, center: [25, 40.25, 10], size: [14, 1.5, 20]}  # U north arm y 39.5-41
  # --- B'. blocks flanking the U (streets y 14-21 south, y 39-46 north)
  - {type: box, center: [26, 6, 7], size: [20, 12, 14]}  # south block, 14 m tall (can be overflown above 14.8 m)
  - {type: box, center: [26, 54, 10], size: [20, 12, 20]}  # north block, full height
  - {type: box, center: [42, 5, 4.5], size: [4, 6, 9]}  # kiosk south
  - {type: box, center: [41.5, 54, 6], size: [5, 8, 12]}  # kiosk north
  - {type: box, center: [40.5, 30, 3], size: [5, 10, 6]}  # low annex in front of the wall (overflown above 6.8 m)
  # --- C. wall with windows at x 46-47 spanning the whole map (y 0-60, z 0-20)
  - {type: box, center: [46.5, 4, 10], size: [1, 8, 20]}  # wall pier y 0-8
  - {type: box, center: [46.5, 10.25, 1.5], size: [1, 4.5, 3]}  # sill under W1 low south
  - {type: box, center: [46.5, 10.25, 13.75], size: [1, 4.5, 12.5]}  # lintel over W1 low south
  - {type: box, center: [46.5, 20.125, 10], size: [1, 15.25, 20]}  # wall pier y 12.5-27.75
  - {type: box, center: [46.5, 30, 4], size: [1, 4.5, 8]}  # sill under W2 centre
  - {type: box, center: [46.5, 30, 16.25], size: [1, 4.5, 7.5]}  # lintel over W2 centre
  - {type: box, center: [46.5, 38.125, 10], size: [1, 11.75, 20]}  # wall pier y 32.25-44
  - {type: box, center: [46.5, 46.25, 4.5], size: [1, 4.5, 9]}  # sill under W3 mid north
  - {type: box, center: [46.5, 46.25, 16.75], size: [1, 4.5, 6.5]}  # lintel over W3 mid north
  - {type: box, center: [46.5, 54.25, 10], size: [1, 11.5, 20]}  # wall pier y 48.5-60
  # --- between wall and passage
  - {type: box, center: [53.5, 6, 8], size: [5, 8, 16]}  # building
  - {type: box, center: [53.5, 53, 5.5], size: [5, 10, 11]}  # building
  - {type: cylinder, center: [53.5, 37, 7], radius: 1.2, height: 14}  # tower
  # --- D. narrow passage x 60-78, gap y 27.75-32.25 (4.5 m), full height
  - {type: box, center: [69, 13.875, 10], size: [18, 27.75, 20]}  # passage south building
  - {type: box, center: [69, 43.125, 10], size: [18, 21.75, 20]}  # passage north building
  # --- E. dynamic crossing plaza x 79-99: no static obstacles
  # --- F. tree clusters and buildings x 100-136
  - {type: cylinder, center: [103, 27, 1.25], radius: 0.35, height: 2.5}  # T1 tree trunk
  - {type: cylinder, center: [103, 27, 7], radius: 2.2, height: 9}  # crown
  - {type: cylinder, center: [106.5, 31.5, 1.5], radius: 0.35, height: 3}  # T1 tree trunk
  - {type: cylinder, center: [106.5, 31.5, 7.5], radius: 2.4, height: 9}  # crown
  - {type: cylinder, center: [103.5, 35.5, 1], radius: 0.35, height: 2}  # T1 tree trunk
  - {type: cylinder, center: [103.5, 35.5, 6], radius: 2, height: 8}  # crown
  - {type: cylinder, center: [110, 27.5, 1.25], radius: 0.35, height: 2.5}  # T1 tree trunk
  - {type: cylinder, center: [110, 27.5, 7], radius: 2.3, height: 9}  # crown
  - {type: cylinder, center: [110.5, 35, 1.5], radius: 0.35, height: 3}  # T1 tree trunk
  - {type: cylinder, center: [110.5, 35, 7], radius: 2.5, height: 8}  # crown
  - {type: cylinder, center: [107, 22.5, 1], radius: 0.35, height: 2}  # T1 tree trunk
  - {type: cylinder, center: [107, 22.5, 6.5], radius: 2.2, height: 9}  # crown
  - {type: cylinder, center: [113.5, 31, 1.25], radius: 0.35, height: 2.5}  # T1 tree trunk
  - {type: cylinder, center: [113.5, 31, 6.5], radius: 2, height: 8}  # crown
  - {type: cylinder, center: [118, 20, 1.25], radius: 0.35, height: 2.5}  # T2 tree trunk
  - {type: cylinder, center: [118, 20, 7], radius: 2.4, height: 9}  # crown
  - {type: cylinder, center: [122, 22, 1.5], radius: 0.35, height: 3}  # T2 tree trunk
  - {type: cylinder, center: [122, 22, 7], radius: 2.2, height: 8}  # crown
  - {type: cylinder, center: [116, 24, 1], radius: 0.35, height: 2}  # T2 tree trunk
  - {type: cylinder, center: [116, 24, 6.5], radius: 2, height: 9}  # crown
  - {type: cylinder, center: [124.5, 18, 1.25], radius: 0.35, height: 2.5}  # T2 tree trunk
  - {type: cylinder, center: [124.5, 18, 6.5], radius: 2.5, height: 8}  # crown
  - {type: cylinder, center: [120, 15.5, 1], radius: 0.35, height: 2}  # T2 tree trunk
  - {type: cylinder, center: [120, 15.5, 6.5], radius: 2.2, height: 9}  # crown
  - {type: cylinder, center: [127, 22.5, 1.25], radius: 0.35, height: 2.5}  # T2 tree trunk
  - {type: cylinder, center: [127, 22.5, 6.5], radius: 2, height: 8}  # crown
  - {type: cylinder, center: [118.5, 38, 1.25], radius: 0.35, height: 2.5}  # T3 tree trunk
  - {type: cylinder, center: [118.5, 38, 7], radius: 2.4, height: 9}  # crown
  - {type: cylinder, center: [122.5, 40, 1.5], radius: 0.35, height: 3}  # T3 tree trunk
  - {type: cylinder, center: [122.5, 40, 7], radius: 2.2, height: 8}  # crown
  - {type: cylinder, center: [126.5, 37.5, 1], radius: 0.35, height: 2}  # T3 tree trunk
  - {type: cylinder, center: [126.5, 37.5, 6.5], radius: 2.5, height: 9}  # crown
  - {type: cylinder, center: [116, 42, 1.25], radius: 0.35, height: 2.5}  # T3 tree trunk
  - {type: cylinder, center: [116, 42, 6.5], radius: 2, height: 8}  # crown
  - {type: cylinder, center: [124, 44.5, 1], radius: 0.35, height: 2}  # T3 tree trunk
  - {type: cylinder, center: [124, 44.5, 6.5], radius: 2.2, height: 9}  # crown
  - {type: cylinder, center: [129, 41.5, 1.25], radius: 0.35, height: 2.5}  # T3 tree trunk
  - {type: cylinder, center: [129, 41.5, 6.5], radius: 2, height: 8}  # crown
  - {type: box, center: [121.5, 30, 10], size: [9, 8, 20]}  # central tower (full height)
  - {type: box, center: [107, 7, 8], size: [12, 14, 16]}  # building
  - {type: box, center: [109, 53, 10], size: [12, 14, 20]}  # building
  - {type: box, center: [132, 9, 9], size: [8, 10, 18], yaw: 0.35}  # yawed building
  - {type: box, center: [133, 51, 10], size: [10, 8, 20], yaw: -0.3}  # yawed building
  - {type: box, center: [132, 30, 4.5], size: [4, 6, 9]}  # pavilion
  # --- G. goal plaza x 136-150
  - {type: box, center: [144, 4, 5], size: [8, 8, 10]}  # building
  - {type: box, center: [144, 56, 5], size: [8, 8, 10]}  # building
  - {type: cylinder, center: [139, 23, 5], radius: 0.4, height: 10}  # lamp post
  - {type: cylinder, center: [139, 37, 5], radius: 0.4, height: 10}  # lamp post
