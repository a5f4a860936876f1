image_width: 320
image_height: 240
camera_name: ceiling_camera
camera_matrix:
  rows: 3
  cols: 3
  data: [1450, 0, 159.5, 0, 1450, 119.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.12, 0.05, 0.0005, -0.0003, 0]
row_time_s: 0.000020000
mount: {x: 0.000000, y: 0.000000, z: 0.200000, roll: 0.000000000, pitch: 0.000000000, yaw: 1.570796327}
