format: thrunmap-world/1
name: map3
description: 'Analogue of the lab floor of Thrun 1998, map 3: a large open lab with one free-standing
  bench island (the single cycle), a corridor and four rooms off it, benches and cabinets along the walls.'
robot:
  start: {x: 3.0, y: 5.0, heading_deg: 0.0}
  radius: 0.25
walls:
- points:
  - [0.0, 0.0]
  - [28.0, 0.0]
  - [28.0, 20.0]
  - [0.0, 20.0]
  thickness: 0.2
  closed: true
- points:
  - [15.0, 0.0]
  - [15.0, 8.925]
  thickness: 0.15
- points:
  - [15.0, 10.275]
  - [15.0, 20.0]
  thickness: 0.15
- points:
  - [17.0, 0.0]
  - [17.0, 1.925]
  thickness: 0.15
- points:
  - [17.0, 3.075]
  - [17.0, 6.925]
  thickness: 0.15
- points:
  - [17.0, 8.075]
  - [17.0, 11.925]
  thickness: 0.15
- points:
  - [17.0, 13.075]
  - [17.0, 16.925]
  thickness: 0.15
- points:
  - [17.0, 18.075]
  - [17.0, 20.0]
  thickness: 0.15
- points:
  - [17.0, 5.0]
  - [28.0, 5.0]
  thickness: 0.15
- points:
  - [17.0, 10.0]
  - [28.0, 10.0]
  thickness: 0.15
- points:
  - [17.0, 15.0]
  - [28.0, 15.0]
  thickness: 0.15
boxes:
- center: [7.0, 10.0]
  size: [6.0, 1.4]
- center: [7.5, 0.52]
  size: [9.0, 0.8]
- center: [7.5, 19.48]
  size: [9.0, 0.8]
- center: [0.47, 10.0]
  size: [0.7, 5.0]
- center: [14.605, 3.0]
  size: [0.6, 2.0]
- center: [14.605, 16.5]
  size: [0.6, 2.0]
- center: [0.42, 3.0]
  size: [0.6, 2.0]
- center: [0.42, 16.5]
  size: [0.6, 2.0]
- center: [27.48, 2.5]
  size: [0.8, 2.0]
- center: [23.0, 4.655]
  size: [1.5, 0.5]
- center: [21.0, 0.32]
  size: [1.5, 0.4]
- center: [27.48, 7.5]
  size: [0.8, 2.0]
- center: [23.0, 9.655]
  size: [1.5, 0.5]
- center: [21.0, 5.295]
  size: [1.5, 0.4]
- center: [27.48, 12.5]
  size: [0.8, 2.0]
- center: [23.0, 14.655]
  size: [1.5, 0.5]
- center: [21.0, 10.295]
  size: [1.5, 0.4]
- center: [27.48, 17.5]
  size: [0.8, 2.0]
- center: [23.0, 19.63]
  size: [1.5, 0.5]
- center: [21.0, 15.295]
  size: [1.5, 0.4]
floor:
- center: [7.0, 5.0]
  size: [4.0, 2.0]
  slip: 3.0
