# Floor plan of synthetic scenario seed 49 (floormap); docs/formats.md
image: floor.png
nominal_resolution: 0.03
occupied_thresh: 0.65
free_thresh: 0.196
landmarks:
- id: 1
  pixel: [79.733, 263.865]
  world: [1.828, 6.952, 2.7]
- id: 2
  pixel: [673.282, 333.76]
  world: [19.05, 4.692, 2.7]
- id: 3
  pixel: [361.378, 93.518]
  world: [10.0, 12.46, 2.7]
labels:
- id: R301
  name: Meeting room
  pixel: [145.728, 380.308]
  yaw_deg: -90.0
  aliases: [meeting room]
- id: R302
  name: Meeting room
  pixel: [288.152, 380.308]
  yaw_deg: -90.0
  aliases: [meeting room]
- id: R303
  name: Office
  pixel: [410.321, 380.308]
  yaw_deg: -90.0
- id: R304
  name: Office
  pixel: [615.792, 380.308]
  yaw_deg: -90.0
- id: B01
  name: Cubicle B01
  pixel: [125.998, 56.909]
  yaw_deg: 90.0
- id: B02
  name: Cubicle B02
  pixel: [198.438, 56.909]
  yaw_deg: 90.0
- id: D49
  name: Johnny's cubicle
  pixel: [270.879, 56.909]
  yaw_deg: 90.0
  aliases: [johnny]
- id: D50
  name: Frederick's cubicle
  pixel: [441.725, 56.909]
  yaw_deg: 90.0
  aliases: [frederick]
- id: B03
  name: Cubicle B03
  pixel: [125.998, 129.652]
  yaw_deg: -90.0
- id: B04
  name: Cubicle B04
  pixel: [198.438, 129.652]
  yaw_deg: -90.0
- id: B05
  name: Cubicle B05
  pixel: [270.879, 129.652]
  yaw_deg: -90.0
- id: B06
  name: Cubicle B06
  pixel: [441.725, 129.652]
  yaw_deg: -90.0
- id: B07
  name: Cubicle B07
  pixel: [514.165, 129.652]
  yaw_deg: -90.0
- id: B08
  name: Cubicle B08
  pixel: [586.606, 129.652]
  yaw_deg: -90.0
- id: B09
  name: Cubicle B09
  pixel: [125.998, 205.192]
  yaw_deg: 90.0
- id: B10
  name: Cubicle B10
  pixel: [198.438, 205.192]
  yaw_deg: 90.0
- id: B11
  name: Cubicle B11
  pixel: [270.879, 205.192]
  yaw_deg: 90.0
- id: B12
  name: Cubicle B12
  pixel: [441.725, 205.192]
  yaw_deg: 90.0
- id: B13
  name: Cubicle B13
  pixel: [514.165, 205.192]
  yaw_deg: 90.0
- id: B14
  name: Cubicle B14
  pixel: [586.606, 205.192]
  yaw_deg: 90.0
- id: TB
  name: Test bench
  pixel: [550.385, 62.901]
  yaw_deg: 90.0
  aliases: [test bench, bench]
