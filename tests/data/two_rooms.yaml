format: thrunmap-world/1
name: two_rooms
description: Two 5 x 8 m rooms joined by a 1 m doorway that closes at t = 20 s; a person walks through the doorway.
robot:
  start: {x: 1.5, y: 1.5, heading_deg: 0}
  radius: 0.25
walls:
  - {points: [[0, 0], [10, 0], [10, 8], [0, 8]], closed: true, thickness: 0.15}
  - {points: [[5, 0], [5, 3.5]], thickness: 0.1}
  - {points: [[5, 4.5], [5, 8]], thickness: 0.1}
boxes:
  - {center: [7.5, 2.0], size: [1.0, 0.6], yaw_deg: 30}
doors:
  - {from: [5, 3.5], to: [5, 4.5], thickness: 0.05, open: true, schedule: [{t: 20, open: false}]}
people:
  - {waypoints: [[2, 4], [8, 5.5]], speed: 0.6, pause: 1.0}
floor:
  - {center: [2.5, 6.0], size: [2, 2], slip: 4}
