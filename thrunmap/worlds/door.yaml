format: thrunmap-world/1
name: door
description: A lab (8 x 6 m) and a corridor (12 x 2 m) joined by one 1 m door that closes at t = 120 s,
  and a longer way round through a side corridor; tests re-planning when a door closes (Thrun 1998, section
  3.2).
robot:
  start: {x: 2.0, y: 2.5, heading_deg: 90.0}
  radius: 0.25
walls:
- points:
  - [0.0, 0.0]
  - [9.6, 0.0]
  - [9.6, 6.0]
  - [12.0, 6.0]
  - [12.0, 8.0]
  - [0.0, 8.0]
  thickness: 0.2
  closed: true
- points:
  - [0.0, 6.0]
  - [2.425, 6.0]
  thickness: 0.15
- points:
  - [3.575, 6.0]
  - [8.0, 6.0]
  thickness: 0.15
- points:
  - [8.0, 0.0]
  - [8.0, 0.525]
  thickness: 0.15
- points:
  - [8.0, 1.675]
  - [8.0, 6.0]
  thickness: 0.15
boxes:
- center: [4.5, 0.52]
  size: [3.0, 0.8]
- center: [0.42, 4.0]
  size: [0.6, 1.2]
- center: [6.5, 5.605]
  size: [1.2, 0.6]
doors:
- from: [2.5, 6.0]
  to: [3.5, 6.0]
  thickness: 0.05
  open: true
  schedule:
  - {t: 120.0, open: false}
