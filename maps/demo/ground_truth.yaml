# Ground truth of a mapcal synthetic scenario (docs/formats.md).
# world_to_slam: SE(2) {x, y, yaw} taking world-frame poses to SLAM-frame poses:
#   p_slam = R(yaw) p_world + (x, y); yaw_slam = yaw_world + yaw.
# time_offset: VLP clock minus SLAM clock, seconds.
# layout_px: floor-plan pixels (u right, v down, origin at the top-left pixel's centre);
# world_to_layout: 2x3 affine, (u, v) = A (x, y, 1).
world_to_slam: {x: -2.515220121, y: 6.727582522, yaw: -2.527649357505}
time_offset: -0.176
labels:
  R301:
    world: [3.742862, 3.18692]
    slam: [-3.738602, 1.966405]
    layout_px: [145.728, 380.308]
    yaw: -1.570796
    name: Meeting room
    region_world: [0.15, 0.15, 4.631333, 3.78692]
  R302:
    world: [7.875342, 3.18692]
    slam: [-7.116419, -0.414296]
    layout_px: [288.152, 380.308]
    yaw: -1.570796
    name: Meeting room
    region_world: [4.751333, 0.15, 10.084375, 3.78692]
  R303:
    world: [11.420088, 3.18692]
    slam: [-10.013833, -2.456407]
    layout_px: [410.321, 380.308]
    yaw: -1.570796
    name: Office
    region_world: [10.204375, 0.15, 14.675713, 3.78692]
  R304:
    world: [17.381902, 3.18692]
    slam: [-14.886916, -5.890979]
    layout_px: [615.792, 380.308]
    yaw: -1.570796
    name: Office
    region_world: [14.795713, 0.15, 19.85, 3.78692]
  B01:
    world: [3.170369, 13.643743]
    slam: [2.753469, -6.251011]
    layout_px: [125.998, 56.909]
    yaw: 1.570796
    name: Cubicle B01
    region_world: [2.149428, 13.087487, 4.19131, 14.85]
  B02:
    world: [5.272251, 13.643743]
    slam: [1.035427, -7.461895]
    layout_px: [198.438, 56.909]
    yaw: 1.570796
    name: Cubicle B02
    region_world: [4.25131, 13.087487, 6.293192, 14.85]
  D49:
    world: [7.374133, 13.643743]
    slam: [-0.682615, -8.672779]
    layout_px: [270.879, 56.909]
    yaw: 1.570796
    name: Johnny's cubicle
    region_world: [6.353192, 13.087487, 8.395074, 14.85]
  D50:
    world: [12.331289, 13.643743]
    slam: [-4.734508, -11.528572]
    layout_px: [441.725, 56.909]
    yaw: 1.570796
    name: Frederick's cubicle
    region_world: [11.310348, 13.087487, 13.35223, 14.85]
  B03:
    world: [3.170369, 11.291654]
    slam: [1.398442, -4.328454]
    layout_px: [125.998, 129.652]
    yaw: -1.570796
    name: Cubicle B03
    region_world: [2.149428, 10.100398, 4.19131, 11.832911]
  B04:
    world: [5.272251, 11.291654]
    slam: [-0.3196, -5.539338]
    layout_px: [198.438, 129.652]
    yaw: -1.570796
    name: Cubicle B04
    region_world: [4.25131, 10.100398, 6.293192, 11.832911]
  B05:
    world: [7.374133, 11.291654]
    slam: [-2.037642, -6.750222]
    layout_px: [270.879, 129.652]
    yaw: -1.570796
    name: Cubicle B05
    region_world: [6.353192, 10.100398, 8.395074, 11.832911]
  B06:
    world: [12.331289, 11.291654]
    slam: [-6.089535, -9.606016]
    layout_px: [441.725, 129.652]
    yaw: -1.570796
    name: Cubicle B06
    region_world: [11.310348, 10.100398, 13.35223, 11.832911]
  B07:
    world: [14.433171, 11.291654]
    slam: [-7.807577, -10.816899]
    layout_px: [514.165, 129.652]
    yaw: -1.570796
    name: Cubicle B07
    region_world: [13.41223, 10.100398, 15.454112, 11.832911]
  B08:
    world: [16.535053, 11.291654]
    slam: [-9.525619, -12.027783]
    layout_px: [586.606, 129.652]
    yaw: -1.570796
    name: Cubicle B08
    region_world: [15.514112, 10.100398, 17.555994, 11.832911]
  B09:
    world: [3.170369, 8.849141]
    slam: [-0.008678, -2.331986]
    layout_px: [125.998, 205.192]
    yaw: 1.570796
    name: Cubicle B09
    region_world: [2.149428, 8.307884, 4.19131, 10.040398]
  B10:
    world: [5.272251, 8.849141]
    slam: [-1.72672, -3.54287]
    layout_px: [198.438, 205.192]
    yaw: 1.570796
    name: Cubicle B10
    region_world: [4.25131, 8.307884, 6.293192, 10.040398]
  B11:
    world: [7.374133, 8.849141]
    slam: [-3.444762, -4.753754]
    layout_px: [270.879, 205.192]
    yaw: 1.570796
    name: Cubicle B11
    region_world: [6.353192, 8.307884, 8.395074, 10.040398]
  B12:
    world: [12.331289, 8.849141]
    slam: [-7.496655, -7.609547]
    layout_px: [441.725, 205.192]
    yaw: 1.570796
    name: Cubicle B12
    region_world: [11.310348, 8.307884, 13.35223, 10.040398]
  B13:
    world: [14.433171, 8.849141]
    slam: [-9.214697, -8.820431]
    layout_px: [514.165, 205.192]
    yaw: 1.570796
    name: Cubicle B13
    region_world: [13.41223, 8.307884, 15.454112, 10.040398]
  B14:
    world: [16.535053, 8.849141]
    slam: [-10.932739, -10.031315]
    layout_px: [586.606, 205.192]
    yaw: 1.570796
    name: Cubicle B14
    region_world: [15.514112, 8.307884, 17.555994, 10.040398]
  TB:
    world: [15.484112, 13.45]
    slam: [-7.423186, -13.186536]
    layout_px: [550.385, 62.901]
    yaw: 1.570796
    name: Test bench
    region_world: [13.38223, 13.087487, 17.585994, 14.85]
corners:
- world: [4.751333, 3.78692]
  slam: [-4.217252, 0.895]
  layout_px: [180.485, 361.752]
  kind: wall
- world: [4.631333, 3.78692]
  slam: [-4.119166, 0.964131]
  layout_px: [176.349, 361.752]
  kind: wall
- world: [10.204375, 3.78692]
  slam: [-8.674473, -2.24647]
  layout_px: [368.422, 361.752]
  kind: wall
- world: [10.084375, 3.78692]
  slam: [-8.576387, -2.177339]
  layout_px: [364.286, 361.752]
  kind: wall
- world: [8.617788, 2.013998]
  slam: [-8.398997, 0.11671]
  layout_px: [313.741, 416.583]
  kind: table
- world: [6.21792, 2.013998]
  slam: [-6.437386, 1.499262]
  layout_px: [231.03, 416.583]
  kind: table
- world: [14.795713, 3.78692]
  slam: [-12.427354, -4.891518]
  layout_px: [526.66, 361.752]
  kind: wall
- world: [14.675713, 3.78692]
  slam: [-12.329268, -4.822386]
  layout_px: [522.524, 361.752]
  kind: wall
- world: [11.804375, 0.15]
  slam: [-12.077497, -0.195467]
  layout_px: [423.565, 474.231]
  kind: desk
- world: [11.804375, 0.85]
  slam: [-11.67423, -0.767635]
  layout_px: [423.565, 452.582]
  kind: desk
- world: [10.404375, 0.85]
  slam: [-10.529895, 0.038898]
  layout_px: [375.314, 452.582]
  kind: desk
- world: [13.075713, 0.15]
  slam: [-13.116667, -0.927879]
  layout_px: [467.381, 474.231]
  kind: desk
- world: [14.475713, 0.85]
  slam: [-13.857736, -2.30658]
  layout_px: [515.631, 452.582]
  kind: desk
- world: [13.075713, 0.85]
  slam: [-12.7134, -1.500047]
  layout_px: [467.381, 452.582]
  kind: desk
- world: [3.292862, 3.78692]
  slam: [-3.025123, 1.735218]
  layout_px: [130.219, 361.752]
  kind: wall
- world: [3.292862, 3.90692]
  slam: [-2.955991, 1.637132]
  layout_px: [130.219, 358.041]
  kind: wall
- world: [4.192862, 3.78692]
  slam: [-3.760767, 1.216733]
  layout_px: [161.237, 361.752]
  kind: wall
- world: [7.425342, 3.78692]
  slam: [-6.40294, -0.645483]
  layout_px: [272.643, 361.752]
  kind: wall
- world: [7.425342, 3.90692]
  slam: [-6.333808, -0.743569]
  layout_px: [272.643, 358.041]
  kind: wall
- world: [4.192862, 3.90692]
  slam: [-3.691636, 1.118647]
  layout_px: [161.237, 358.041]
  kind: wall
- world: [8.325342, 3.78692]
  slam: [-7.138584, -1.163969]
  layout_px: [303.662, 361.752]
  kind: wall
- world: [10.970088, 3.78692]
  slam: [-9.300354, -2.687594]
  layout_px: [394.812, 361.752]
  kind: wall
- world: [10.970088, 3.90692]
  slam: [-9.231223, -2.78568]
  layout_px: [394.812, 358.041]
  kind: wall
- world: [8.325342, 3.90692]
  slam: [-7.069453, -1.262054]
  layout_px: [303.662, 358.041]
  kind: wall
- world: [11.870088, 3.78692]
  slam: [-10.035999, -3.20608]
  layout_px: [425.83, 361.752]
  kind: wall
- world: [16.931902, 3.78692]
  slam: [-14.173437, -6.122166]
  layout_px: [600.283, 361.752]
  kind: wall
- world: [16.931902, 3.90692]
  slam: [-14.104306, -6.220252]
  layout_px: [600.283, 358.041]
  kind: wall
- world: [11.870088, 3.90692]
  slam: [-9.966867, -3.304166]
  layout_px: [425.83, 358.041]
  kind: wall
- world: [17.831902, 3.78692]
  slam: [-14.909081, -6.640651]
  layout_px: [631.301, 361.752]
  kind: wall
- world: [17.831902, 3.90692]
  slam: [-14.83995, -6.738737]
  layout_px: [631.301, 358.041]
  kind: wall
- world: [3.579894, 5.476949]
  slam: [-2.28612, 0.188459]
  layout_px: [140.112, 309.484]
  kind: wall
- world: [3.579894, 5.596949]
  slam: [-2.216989, 0.090374]
  layout_px: [140.112, 305.773]
  kind: wall
- world: [4.979894, 5.476949]
  slam: [-3.430456, -0.618074]
  layout_px: [188.362, 309.484]
  kind: wall
- world: [8.733503, 5.476949]
  slam: [-6.49859, -2.780509]
  layout_px: [317.729, 309.484]
  kind: wall
- world: [8.733503, 5.596949]
  slam: [-6.429459, -2.878595]
  layout_px: [317.729, 305.773]
  kind: wall
- world: [4.979894, 5.596949]
  slam: [-3.361324, -0.71616]
  layout_px: [188.362, 305.773]
  kind: wall
- world: [10.133503, 5.476949]
  slam: [-7.642926, -3.587042]
  layout_px: [365.979, 309.484]
  kind: wall
- world: [15.301457, 5.476949]
  slam: [-11.867122, -6.564275]
  layout_px: [544.09, 309.484]
  kind: wall
- world: [15.301457, 5.596949]
  slam: [-11.797991, -6.662361]
  layout_px: [544.09, 305.773]
  kind: wall
- world: [10.133503, 5.596949]
  slam: [-7.573795, -3.685128]
  layout_px: [365.979, 305.773]
  kind: wall
- world: [16.701457, 5.476949]
  slam: [-13.011458, -7.370809]
  layout_px: [592.341, 309.484]
  kind: wall
- world: [16.701457, 5.596949]
  slam: [-12.942326, -7.468895]
  layout_px: [592.341, 305.773]
  kind: wall
- world: [2.089428, 13.087487]
  slam: [3.316554, -5.173612]
  layout_px: [88.744, 74.112]
  kind: partition
- world: [2.149428, 13.087487]
  slam: [3.267511, -5.208177]
  layout_px: [90.811, 74.112]
  kind: partition
- world: [2.089428, 14.85]
  slam: [4.33193, -6.61426]
  layout_px: [88.744, 19.603]
  kind: partition
- world: [4.19131, 13.087487]
  slam: [1.598513, -6.384495]
  layout_px: [161.184, 74.112]
  kind: partition
- world: [4.25131, 13.087487]
  slam: [1.54947, -6.419061]
  layout_px: [163.252, 74.112]
  kind: partition
- world: [2.149428, 14.2]
  slam: [3.908425, -6.117526]
  layout_px: [90.811, 39.705]
  kind: desk
- world: [4.19131, 14.2]
  slam: [2.239426, -7.293845]
  layout_px: [161.184, 39.705]
  kind: desk
- world: [6.293192, 13.087487]
  slam: [-0.119529, -7.595379]
  layout_px: [233.624, 74.112]
  kind: partition
- world: [6.353192, 13.087487]
  slam: [-0.168572, -7.629945]
  layout_px: [235.692, 74.112]
  kind: partition
- world: [4.25131, 14.2]
  slam: [2.190383, -7.32841]
  layout_px: [163.252, 39.705]
  kind: desk
- world: [6.293192, 14.2]
  slam: [0.521384, -8.504728]
  layout_px: [233.624, 39.705]
  kind: desk
- world: [8.395074, 13.087487]
  slam: [-1.837571, -8.806263]
  layout_px: [306.065, 74.112]
  kind: partition
- world: [8.455074, 13.087487]
  slam: [-1.886614, -8.840829]
  layout_px: [308.133, 74.112]
  kind: partition
- world: [8.455074, 14.85]
  slam: [-0.871238, -10.281477]
  layout_px: [308.133, 19.603]
  kind: partition
- world: [6.353192, 14.2]
  slam: [0.472341, -8.539294]
  layout_px: [235.692, 39.705]
  kind: desk
- world: [8.395074, 14.2]
  slam: [-1.196657, -9.715612]
  layout_px: [306.065, 39.705]
  kind: desk
- world: [11.250348, 13.087487]
  slam: [-4.171423, -10.451173]
  layout_px: [404.471, 74.112]
  kind: partition
- world: [11.310348, 13.087487]
  slam: [-4.220466, -10.485739]
  layout_px: [406.538, 74.112]
  kind: partition
- world: [11.250348, 14.85]
  slam: [-3.156047, -11.891821]
  layout_px: [404.471, 19.603]
  kind: partition
- world: [13.35223, 13.087487]
  slam: [-5.889465, -11.662057]
  layout_px: [476.911, 74.112]
  kind: partition
- world: [13.41223, 13.087487]
  slam: [-5.938508, -11.696622]
  layout_px: [478.979, 74.112]
  kind: partition
- world: [11.310348, 14.2]
  slam: [-3.579552, -11.395088]
  layout_px: [406.538, 39.705]
  kind: desk
- world: [13.35223, 14.2]
  slam: [-5.248551, -12.571406]
  layout_px: [476.911, 39.705]
  kind: desk
- world: [2.149428, 11.832911]
  slam: [2.544757, -4.182709]
  layout_px: [90.811, 112.913]
  kind: partition
- world: [2.089428, 11.832911]
  slam: [2.5938, -4.148143]
  layout_px: [88.744, 112.913]
  kind: partition
- world: [4.25131, 11.832911]
  slam: [0.826715, -5.393593]
  layout_px: [163.252, 112.913]
  kind: partition
- world: [4.19131, 11.832911]
  slam: [0.875758, -5.359027]
  layout_px: [161.184, 112.913]
  kind: partition
- world: [4.19131, 10.750398]
  slam: [0.252127, -4.4742]
  layout_px: [161.184, 146.392]
  kind: desk
- world: [2.149428, 10.750398]
  slam: [1.921126, -3.297881]
  layout_px: [90.811, 146.392]
  kind: desk
- world: [6.353192, 11.832911]
  slam: [-0.891327, -6.604477]
  layout_px: [235.692, 112.913]
  kind: partition
- world: [6.293192, 11.832911]
  slam: [-0.842284, -6.569911]
  layout_px: [233.624, 112.913]
  kind: partition
- world: [6.293192, 10.750398]
  slam: [-1.465915, -5.685083]
  layout_px: [233.624, 146.392]
  kind: desk
- world: [4.25131, 10.750398]
  slam: [0.203084, -4.508765]
  layout_px: [163.252, 146.392]
  kind: desk
- world: [8.455074, 11.832911]
  slam: [-2.609369, -7.815361]
  layout_px: [308.133, 112.913]
  kind: partition
- world: [8.395074, 11.832911]
  slam: [-2.560326, -7.780795]
  layout_px: [306.065, 112.913]
  kind: partition
- world: [8.395074, 10.750398]
  slam: [-3.183956, -6.895967]
  layout_px: [306.065, 146.392]
  kind: desk
- world: [6.353192, 10.750398]
  slam: [-1.514958, -5.719649]
  layout_px: [235.692, 146.392]
  kind: desk
- world: [11.310348, 11.832911]
  slam: [-4.943221, -9.46027]
  layout_px: [406.538, 112.913]
  kind: partition
- world: [11.250348, 11.832911]
  slam: [-4.894178, -9.425705]
  layout_px: [404.471, 112.913]
  kind: partition
- world: [13.41223, 11.832911]
  slam: [-6.661262, -10.671154]
  layout_px: [478.979, 112.913]
  kind: partition
- world: [13.35223, 11.832911]
  slam: [-6.612219, -10.636589]
  layout_px: [476.911, 112.913]
  kind: partition
- world: [13.35223, 10.750398]
  slam: [-7.23585, -9.751761]
  layout_px: [476.911, 146.392]
  kind: desk
- world: [11.310348, 10.750398]
  slam: [-5.566851, -8.575443]
  layout_px: [406.538, 146.392]
  kind: desk
- world: [15.514112, 11.832911]
  slam: [-8.379304, -11.882038]
  layout_px: [551.419, 112.913]
  kind: partition
- world: [15.454112, 11.832911]
  slam: [-8.330261, -11.847472]
  layout_px: [549.351, 112.913]
  kind: partition
- world: [15.454112, 10.750398]
  slam: [-8.953892, -10.962645]
  layout_px: [549.351, 146.392]
  kind: desk
- world: [13.41223, 10.750398]
  slam: [-7.284893, -9.786327]
  layout_px: [478.979, 146.392]
  kind: desk
- world: [17.615994, 11.832911]
  slam: [-10.097346, -13.092922]
  layout_px: [623.86, 112.913]
  kind: partition
- world: [17.555994, 11.832911]
  slam: [-10.048303, -13.058356]
  layout_px: [621.792, 112.913]
  kind: partition
- world: [17.555994, 10.750398]
  slam: [-10.671934, -12.173529]
  layout_px: [621.792, 146.392]
  kind: desk
- world: [15.514112, 10.750398]
  slam: [-9.002935, -10.99721]
  layout_px: [551.419, 146.392]
  kind: desk
- world: [2.089428, 8.307884]
  slam: [0.563049, -1.266848]
  layout_px: [88.744, 221.931]
  kind: partition
- world: [2.149428, 8.307884]
  slam: [0.514006, -1.301413]
  layout_px: [90.811, 221.931]
  kind: partition
- world: [4.19131, 8.307884]
  slam: [-1.154993, -2.477731]
  layout_px: [161.184, 221.931]
  kind: partition
- world: [4.25131, 8.307884]
  slam: [-1.204036, -2.512297]
  layout_px: [163.252, 221.931]
  kind: partition
- world: [2.149428, 9.390398]
  slam: [1.137637, -2.186241]
  layout_px: [90.811, 188.452]
  kind: desk
- world: [4.19131, 9.390398]
  slam: [-0.531362, -3.362559]
  layout_px: [161.184, 188.452]
  kind: desk
- world: [6.293192, 8.307884]
  slam: [-2.873035, -3.688615]
  layout_px: [233.624, 221.931]
  kind: partition
- world: [6.353192, 8.307884]
  slam: [-2.922078, -3.723181]
  layout_px: [235.692, 221.931]
  kind: partition
- world: [4.25131, 9.390398]
  slam: [-0.580405, -3.397125]
  layout_px: [163.252, 188.452]
  kind: desk
- world: [6.293192, 9.390398]
  slam: [-2.249404, -4.573443]
  layout_px: [233.624, 188.452]
  kind: desk
- world: [8.395074, 8.307884]
  slam: [-4.591076, -4.899499]
  layout_px: [306.065, 221.931]
  kind: partition
- world: [8.455074, 8.307884]
  slam: [-4.640119, -4.934065]
  layout_px: [308.133, 221.931]
  kind: partition
- world: [6.353192, 9.390398]
  slam: [-2.298447, -4.608009]
  layout_px: [235.692, 188.452]
  kind: desk
- world: [8.395074, 9.390398]
  slam: [-3.967446, -5.784327]
  layout_px: [306.065, 188.452]
  kind: desk
- world: [11.250348, 8.307884]
  slam: [-6.924928, -6.544409]
  layout_px: [404.471, 221.931]
  kind: partition
- world: [11.310348, 8.307884]
  slam: [-6.973971, -6.578975]
  layout_px: [406.538, 221.931]
  kind: partition
- world: [13.35223, 8.307884]
  slam: [-8.64297, -7.755293]
  layout_px: [476.911, 221.931]
  kind: partition
- world: [13.41223, 8.307884]
  slam: [-8.692013, -7.789858]
  layout_px: [478.979, 221.931]
  kind: partition
- world: [11.310348, 9.390398]
  slam: [-6.350341, -7.463802]
  layout_px: [406.538, 188.452]
  kind: desk
- world: [13.35223, 9.390398]
  slam: [-8.019339, -8.64012]
  layout_px: [476.911, 188.452]
  kind: desk
- world: [15.454112, 8.307884]
  slam: [-10.361012, -8.966177]
  layout_px: [549.351, 221.931]
  kind: partition
- world: [15.514112, 8.307884]
  slam: [-10.410055, -9.000742]
  layout_px: [551.419, 221.931]
  kind: partition
- world: [13.41223, 9.390398]
  slam: [-8.068382, -8.674686]
  layout_px: [478.979, 188.452]
  kind: desk
- world: [15.454112, 9.390398]
  slam: [-9.737381, -9.851004]
  layout_px: [549.351, 188.452]
  kind: desk
- world: [17.555994, 8.307884]
  slam: [-12.079054, -10.17706]
  layout_px: [621.792, 221.931]
  kind: partition
- world: [17.615994, 8.307884]
  slam: [-12.128097, -10.211626]
  layout_px: [623.86, 221.931]
  kind: partition
- world: [15.514112, 9.390398]
  slam: [-9.786424, -9.88557]
  layout_px: [551.419, 188.452]
  kind: desk
- world: [17.555994, 9.390398]
  slam: [-11.455423, -11.061888]
  layout_px: [621.792, 188.452]
  kind: desk
- world: [13.48223, 14.05]
  slam: [-5.441225, -12.523691]
  layout_px: [481.391, 44.344]
  kind: bench
- world: [17.485994, 14.05]
  slam: [-8.713832, -14.83024]
  layout_px: [619.379, 44.344]
  kind: bench
- world: [17.485994, 14.85]
  slam: [-8.252956, -15.484146]
  layout_px: [619.379, 19.603]
  kind: bench
- world: [0.585129, 9.852833]
  slam: [2.682675, -1.663043]
  layout_px: [36.898, 174.151]
  kind: pillar
- world: [0.585129, 10.287962]
  slam: [2.93335, -2.018709]
  layout_px: [36.898, 160.693]
  kind: pillar
- world: [0.15, 10.287962]
  slam: [3.289017, -1.768034]
  layout_px: [21.902, 160.693]
  kind: pillar
- world: [19.414871, 9.852833]
  slam: [-12.70843, -12.510765]
  layout_px: [685.857, 174.151]
  kind: pillar
- world: [19.85, 9.852833]
  slam: [-13.064097, -12.761441]
  layout_px: [700.854, 174.151]
  kind: pillar
- world: [19.85, 10.287962]
  slam: [-12.813421, -13.117107]
  layout_px: [700.854, 160.693]
  kind: pillar
- world: [19.414871, 10.287962]
  slam: [-12.457754, -12.866432]
  layout_px: [685.857, 160.693]
  kind: pillar
slam_to_world: {x: 1.819830085, y: 6.94801535, yaw: 2.527649357505}
world_to_layout:
- [34.464559222, 0.0, 16.732279611]
- [0.0, -30.927130494, 478.870522663]
layout_scale_error: [0.033936777, -0.072186085]
layout_true_resolution: [0.029015314, 0.03233407]
layout_changes:
- kind: desk
  world_box: [18.25, 0.15, 19.65, 0.85]
  moved_m: [0.30681, -0.139287]
- kind: table
  world_box: [1.382367, 0.922922, 3.398967, 2.013998]
  moved_m: [0.108477, -0.489502]
- kind: desk
  world_box: [14.995713, 0.15, 16.395713, 0.85]
  moved_m: null
landmarks:
  1:
    world: [1.828, 6.952, 2.7]
    slam: [-0.004382, -0.007964]
    layout_px: [79.733, 263.865]
  2:
    world: [19.05, 4.692, 2.7]
    slam: [-15.383322, -8.082189]
    layout_px: [673.282, 333.76]
  3:
    world: [10.0, 12.46, 2.7]
    slam: [-3.510902, -9.217957]
    layout_px: [361.378, 93.518]
start_pose_world: [1.81983, 6.948015, 2.527649]
building_size: [20.0, 15.0]
slam_clock_t0: 1700000000.0
tour: {duration_s: 631.731, length_m: 118.557, scans_mapped: 1580, slam_poses: 12635, vlp_observations: 409}
slam_drift_max_m: 0.0276
slam_drift_max_yaw: 0.006101
odometry: {frame: odom = the start pose (= SLAM frame at t0), rate_hz: 10.0, scale_error: -0.003107893,
  yaw_scale_error: 0.005941142, yaw_bias: 0.000043924, drift_max_m: 2.9558, drift_end_m: 0.6861}
generator: mapcal.synth 0.1.0
params: {seed: 49, width: 20.0, height: 15.0, landmarks: 3, layout_kind: floormap, resolution: 0.05, plan_resolution: 0.03,
  truth_resolution: 0.02, light_height: 2.7, view_radius: 0.6, vlp_sigma: 0.03, vlp_rate: 10.0, slam_rate: 20.0,
  scan_rate: 2.5, lidar_beams: 360, range_min: 0.12, range_max: 3.5, range_sigma: 0.01, drift_amplitude: 0.03}
