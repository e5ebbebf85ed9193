format: thrunmap-world/1
name: loop
description: 'Analogue of the 60 x 20 m corridor loop of Thrun 1998 (section 4): a 2 m wide featureless
  corridor round a closed block, 156 m along its centreline, with a few shallow door recesses; one cycle.'
robot:
  start: {x: 5.0, y: 1.0, heading_deg: 0.0}
  radius: 0.25
walls:
- points:
  - [0.0, 0.0]
  - [11.4, 0.0]
  - [11.4, -0.5]
  - [12.6, -0.5]
  - [12.6, 0.0]
  - [29.9, 0.0]
  - [29.9, -0.5]
  - [31.1, -0.5]
  - [31.1, 0.0]
  - [48.4, 0.0]
  - [48.4, -0.5]
  - [49.6, -0.5]
  - [49.6, 0.0]
  - [61.0, 0.0]
  - [61.0, 21.0]
  - [49.6, 21.0]
  - [49.6, 21.5]
  - [48.4, 21.5]
  - [48.4, 21.0]
  - [31.1, 21.0]
  - [31.1, 21.5]
  - [29.9, 21.5]
  - [29.9, 21.0]
  - [12.6, 21.0]
  - [12.6, 21.5]
  - [11.4, 21.5]
  - [11.4, 21.0]
  - [0.0, 21.0]
  thickness: 0.2
  closed: true
- points:
  - [2.0, 2.0]
  - [59.0, 2.0]
  - [59.0, 19.0]
  - [2.0, 19.0]
  thickness: 0.2
  closed: true
