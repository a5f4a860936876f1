# Floor plan of synthetic scenario seed 49 (floormap); DESIGN.md 4.2
image: floor.png
nominal_resolution: 0.03
occupied_thresh: 0.65
free_thresh: 0.196
landmarks:
- id: 1
  pixel: [79.733, 229.969]
  world: [1.828, 8.048, 2.7]
- id: 2
  pixel: [673.282, 160.074]
  world: [19.05, 10.308, 2.7]
- id: 3
  pixel: [361.378, 400.316]
  world: [10.0, 2.54, 2.7]
labels:
- id: R301
  name: Meeting room
  pixel: [145.728, 113.526]
  yaw_deg: 90.0
  aliases: [meeting room]
- id: R302
  name: Meeting room
  pixel: [288.152, 113.526]
  yaw_deg: 90.0
  aliases: [meeting room]
- id: R303
  name: Office
  pixel: [410.321, 113.526]
  yaw_deg: 90.0
- id: R304
  name: Office
  pixel: [615.792, 113.526]
  yaw_deg: 90.0
- id: B01
  name: Cubicle B01
  pixel: [125.998, 436.925]
  yaw_deg: -90.0
- id: B02
  name: Cubicle B02
  pixel: [198.438, 436.925]
  yaw_deg: -90.0
- id: D49
  name: Johnny's cubicle
  pixel: [270.879, 436.925]
  yaw_deg: -90.0
  aliases: [johnny]
- id: D50
  name: Frederick's cubicle
  pixel: [441.725, 436.925]
  yaw_deg: -90.0
  aliases: [frederick]
- id: B03
  name: Cubicle B03
  pixel: [125.998, 364.182]
  yaw_deg: 90.0
- id: B04
  name: Cubicle B04
  pixel: [198.438, 364.182]
  yaw_deg: 90.0
- id: B05
  name: Cubicle B05
  pixel: [270.879, 364.182]
  yaw_deg: 90.0
- id: B06
  name: Cubicle B06
  pixel: [441.725, 364.182]
  yaw_deg: 90.0
- id: B07
  name: Cubicle B07
  pixel: [514.165, 364.182]
  yaw_deg: 90.0
- id: B08
  name: Cubicle B08
  pixel: [586.606, 364.182]
  yaw_deg: 90.0
- id: B09
  name: Cubicle B09
  pixel: [125.998, 288.642]
  yaw_deg: -90.0
- id: B10
  name: Cubicle B10
  pixel: [198.438, 288.642]
  yaw_deg: -90.0
- id: B11
  name: Cubicle B11
  pixel: [270.879, 288.642]
  yaw_deg: -90.0
- id: B12
  name: Cubicle B12
  pixel: [441.725, 288.642]
  yaw_deg: -90.0
- id: B13
  name: Cubicle B13
  pixel: [514.165, 288.642]
  yaw_deg: -90.0
- id: B14
  name: Cubicle B14
  pixel: [586.606, 288.642]
  yaw_deg: -90.0
- id: TB
  name: Test bench
  pixel: [550.385, 430.933]
  yaw_deg: -90.0
  aliases: [test bench, bench]
