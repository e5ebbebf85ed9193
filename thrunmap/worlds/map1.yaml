format: thrunmap-world/1
name: map1
description: 'Analogue of the 1994 AAAI mobile robot competition arena (Thrun 1998, map 1): a 32 x 23
  m hall with an open area, partition walls forming rooms and a corridor, and free-standing partitions
  and tables that make about eight cycles.'
robot:
  start: {x: 16.5, y: 10.5, heading_deg: 0.0}
  radius: 0.25
walls:
- points:
  - [0.0, 0.0]
  - [32.0, 0.0]
  - [32.0, 23.0]
  - [0.0, 23.0]
  thickness: 0.2
  closed: true
- points:
  - [0.0, 16.0]
  - [5.425, 16.0]
  thickness: 0.15
- points:
  - [6.575, 16.0]
  - [8.925, 16.0]
  thickness: 0.15
- points:
  - [10.075, 16.0]
  - [13.925, 16.0]
  thickness: 0.15
- points:
  - [15.075, 16.0]
  - [19.425, 16.0]
  thickness: 0.15
- points:
  - [20.575, 16.0]
  - [27.425, 16.0]
  thickness: 0.15
- points:
  - [28.575, 16.0]
  - [32.0, 16.0]
  thickness: 0.15
- points:
  - [8.0, 16.0]
  - [8.0, 23.0]
  thickness: 0.15
- points:
  - [16.0, 16.0]
  - [16.0, 23.0]
  thickness: 0.15
- points:
  - [24.0, 16.0]
  - [24.0, 19.425]
  thickness: 0.15
- points:
  - [24.0, 20.575]
  - [24.0, 23.0]
  thickness: 0.15
- points:
  - [22.0, 9.0]
  - [23.925, 9.0]
  thickness: 0.15
- points:
  - [25.075, 9.0]
  - [29.425, 9.0]
  thickness: 0.15
- points:
  - [30.575, 9.0]
  - [32.0, 9.0]
  thickness: 0.15
- points:
  - [27.0, 0.0]
  - [27.0, 9.0]
  thickness: 0.15
- points:
  - [22.0, 0.0]
  - [22.0, 1.925]
  thickness: 0.15
- points:
  - [22.0, 3.075]
  - [22.0, 9.0]
  thickness: 0.15
- points:
  - [3.0, 3.2]
  - [15.0, 3.2]
  thickness: 0.15
- points:
  - [5.0, 7.0]
  - [5.0, 11.0]
  - [9.0, 11.0]
  thickness: 0.15
- points:
  - [14.0, 7.5]
  - [14.0, 12.5]
  thickness: 0.15
boxes:
- center: [18.5, 12.0]
  size: [2.0, 1.0]
- center: [10.5, 6.5]
  size: [1.2, 1.2]
- center: [0.37, 20.0]
  size: [0.5, 1.5]
- center: [29.0, 22.48]
  size: [1.6, 0.8]
- center: [12.0, 22.48]
  size: [2.4, 0.8]
- center: [24.5, 0.52]
  size: [2.0, 0.8]
- center: [31.58, 4.5]
  size: [0.6, 1.2]
- center: [3.5, 22.48]
  size: [2.0, 0.8]
- center: [22.0, 22.48]
  size: [1.6, 0.8]
- center: [31.58, 12.5]
  size: [0.6, 3.0]
- center: [27.0, 9.395]
  size: [2.5, 0.6]
- center: [21.605, 6.5]
  size: [0.6, 2.0]
- center: [0.42, 8.0]
  size: [0.6, 2.0]
- center: [8.295, 19.5]
  size: [0.4, 2.0]
people:
- waypoints:
  - [17.0, 14.2]
  - [30.0, 14.2]
  radius: 0.25
  speed: 0.6
  pause: 3.0
  loop: false
- waypoints:
  - [2.0, 6.0]
  - [2.0, 13.5]
  - [11.0, 13.5]
  radius: 0.25
  speed: 0.8
  pause: 2.0
  loop: false
floor:
- center: [9.0, 1.6]
  size: [10.0, 2.4]
  slip: 3.0
- center: [20.0, 20.0]
  size: [3.0, 3.0]
  slip: 2.5
