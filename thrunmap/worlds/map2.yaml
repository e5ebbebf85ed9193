format: thrunmap-world/1
name: map2
description: 'Analogue of the office wing of Thrun 1998, map 2: a 2 m corridor with offices on both sides,
  each with one 0.9-1.0 m door and furniture against the walls, so the free space has no cycles.'
robot:
  start: {x: 3.0, y: 6.0, heading_deg: 0.0}
  radius: 0.25
walls:
- points:
  - [0.0, 0.0]
  - [27.5, 0.0]
  - [27.5, 12.0]
  - [0.0, 12.0]
  thickness: 0.2
  closed: true
- points:
  - [0.0, 5.0]
  - [0.525, 5.0]
  thickness: 0.15
- points:
  - [1.625, 5.0]
  - [4.525, 5.0]
  thickness: 0.15
- points:
  - [5.625, 5.0]
  - [8.525, 5.0]
  thickness: 0.15
- points:
  - [9.625, 5.0]
  - [12.525, 5.0]
  thickness: 0.15
- points:
  - [13.625, 5.0]
  - [16.025, 5.0]
  thickness: 0.15
- points:
  - [17.125, 5.0]
  - [20.025, 5.0]
  thickness: 0.15
- points:
  - [21.125, 5.0]
  - [23.525, 5.0]
  thickness: 0.15
- points:
  - [24.625, 5.0]
  - [27.5, 5.0]
  thickness: 0.15
- points:
  - [0.0, 7.0]
  - [2.825, 7.0]
  thickness: 0.15
- points:
  - [3.975, 7.0]
  - [6.825, 7.0]
  thickness: 0.15
- points:
  - [7.975, 7.0]
  - [10.825, 7.0]
  thickness: 0.15
- points:
  - [11.975, 7.0]
  - [14.825, 7.0]
  thickness: 0.15
- points:
  - [15.975, 7.0]
  - [18.325, 7.0]
  thickness: 0.15
- points:
  - [19.475, 7.0]
  - [21.825, 7.0]
  thickness: 0.15
- points:
  - [22.975, 7.0]
  - [25.825, 7.0]
  thickness: 0.15
- points:
  - [26.975, 7.0]
  - [27.5, 7.0]
  thickness: 0.15
- points:
  - [4.0, 0.0]
  - [4.0, 5.0]
  thickness: 0.15
- points:
  - [8.0, 0.0]
  - [8.0, 5.0]
  thickness: 0.15
- points:
  - [12.0, 0.0]
  - [12.0, 5.0]
  thickness: 0.15
- points:
  - [15.5, 0.0]
  - [15.5, 5.0]
  thickness: 0.15
- points:
  - [19.5, 0.0]
  - [19.5, 5.0]
  thickness: 0.15
- points:
  - [23.0, 0.0]
  - [23.0, 5.0]
  thickness: 0.15
- points:
  - [4.5, 7.0]
  - [4.5, 12.0]
  thickness: 0.15
- points:
  - [8.5, 7.0]
  - [8.5, 12.0]
  thickness: 0.15
- points:
  - [12.5, 7.0]
  - [12.5, 12.0]
  thickness: 0.15
- points:
  - [16.5, 7.0]
  - [16.5, 12.0]
  thickness: 0.15
- points:
  - [20.0, 7.0]
  - [20.0, 12.0]
  thickness: 0.15
- points:
  - [23.5, 7.0]
  - [23.5, 12.0]
  thickness: 0.15
boxes:
- center: [2.3, 0.52]
  size: [1.8, 0.8]
- center: [3.655, 4.405]
  size: [0.5, 1.0]
- center: [0.32, 1.8]
  size: [0.4, 1.6]
- center: [6.3, 0.52]
  size: [1.8, 0.8]
- center: [7.655, 4.405]
  size: [0.5, 1.0]
- center: [10.3, 0.52]
  size: [1.8, 0.8]
- center: [11.655, 4.405]
  size: [0.5, 1.0]
- center: [8.295, 1.8]
  size: [0.4, 1.6]
- center: [14.05, 0.52]
  size: [1.8, 0.8]
- center: [15.155, 4.405]
  size: [0.5, 1.0]
- center: [17.8, 0.52]
  size: [1.8, 0.8]
- center: [19.155, 4.405]
  size: [0.5, 1.0]
- center: [15.795, 1.8]
  size: [0.4, 1.6]
- center: [21.55, 0.52]
  size: [1.8, 0.8]
- center: [22.655, 4.405]
  size: [0.5, 1.0]
- center: [25.55, 0.52]
  size: [1.8, 0.8]
- center: [27.13, 4.405]
  size: [0.5, 1.0]
- center: [23.295, 1.8]
  size: [0.4, 1.6]
- center: [1.95, 11.48]
  size: [1.8, 0.8]
- center: [0.37, 7.595]
  size: [0.5, 1.0]
- center: [6.2, 11.48]
  size: [1.8, 0.8]
- center: [4.845, 7.595]
  size: [0.5, 1.0]
- center: [8.205, 9.8]
  size: [0.4, 1.6]
- center: [10.2, 11.48]
  size: [1.8, 0.8]
- center: [8.845, 7.595]
  size: [0.5, 1.0]
- center: [14.2, 11.48]
  size: [1.8, 0.8]
- center: [12.845, 7.595]
  size: [0.5, 1.0]
- center: [16.205, 9.8]
  size: [0.4, 1.6]
- center: [17.95, 11.48]
  size: [1.8, 0.8]
- center: [16.845, 7.595]
  size: [0.5, 1.0]
- center: [21.45, 11.48]
  size: [1.8, 0.8]
- center: [20.345, 7.595]
  size: [0.5, 1.0]
- center: [23.205, 9.8]
  size: [0.4, 1.6]
- center: [25.2, 11.48]
  size: [1.8, 0.8]
- center: [23.845, 7.595]
  size: [0.5, 1.0]
- center: [0.345, 6.0]
  size: [0.45, 1.2]
