# Ground truth of a mapcal synthetic scenario (DESIGN.md 6.4).
# world_to_slam: SE(2) {x, y, yaw} taking world-frame poses to SLAM-frame poses:
#   p_slam = R(yaw) p_world + (x, y); yaw_slam = yaw_world + yaw.
# time_offset: VLP clock minus SLAM clock, seconds.
# layout_px: floor-plan pixels (u right, v down, origin at the top-left pixel's centre);
# world_to_layout: 2x3 affine, (u, v) = A (x, y, 1).
world_to_slam: {x: -3.146620364, y: 7.623433923, yaw: -2.527649357505}
time_offset: -0.176
labels:
  R301:
    world: [3.742862, 11.81308]
    slam: [0.599487, -4.188618]
    layout_px: [145.728, 113.526]
    yaw: 1.570796
    name: Meeting room
    region_world: [0.15, 11.21308, 4.631333, 14.85]
  R302:
    world: [7.875342, 11.81308]
    slam: [-2.77833, -6.569319]
    layout_px: [288.152, 113.526]
    yaw: 1.570796
    name: Meeting room
    region_world: [4.751333, 11.21308, 10.084375, 14.85]
  R303:
    world: [11.420088, 11.81308]
    slam: [-5.675745, -8.61143]
    layout_px: [410.321, 113.526]
    yaw: 1.570796
    name: Office
    region_world: [10.204375, 11.21308, 14.675713, 14.85]
  R304:
    world: [17.381902, 11.81308]
    slam: [-10.548828, -12.046002]
    layout_px: [615.792, 113.526]
    yaw: 1.570796
    name: Office
    region_world: [14.795713, 11.21308, 19.85, 14.85]
  B01:
    world: [3.170369, 1.356257]
    slam: [-4.956692, 4.688419]
    layout_px: [125.998, 436.925]
    yaw: -1.570796
    name: Cubicle B01
    region_world: [2.149428, 0.15, 4.19131, 1.912513]
  B02:
    world: [5.272251, 1.356257]
    slam: [-6.674734, 3.477535]
    layout_px: [198.438, 436.925]
    yaw: -1.570796
    name: Cubicle B02
    region_world: [4.25131, 0.15, 6.293192, 1.912513]
  D49:
    world: [7.374133, 1.356257]
    slam: [-8.392776, 2.266651]
    layout_px: [270.879, 436.925]
    yaw: -1.570796
    name: Johnny's cubicle
    region_world: [6.353192, 0.15, 8.395074, 1.912513]
  D50:
    world: [12.331289, 1.356257]
    slam: [-12.44467, -0.589142]
    layout_px: [441.725, 436.925]
    yaw: -1.570796
    name: Frederick's cubicle
    region_world: [11.310348, 0.15, 13.35223, 1.912513]
  B03:
    world: [3.170369, 3.708346]
    slam: [-3.601666, 2.765862]
    layout_px: [125.998, 364.182]
    yaw: 1.570796
    name: Cubicle B03
    region_world: [2.149428, 3.167089, 4.19131, 4.899602]
  B04:
    world: [5.272251, 3.708346]
    slam: [-5.319707, 1.554978]
    layout_px: [198.438, 364.182]
    yaw: 1.570796
    name: Cubicle B04
    region_world: [4.25131, 3.167089, 6.293192, 4.899602]
  B05:
    world: [7.374133, 3.708346]
    slam: [-7.037749, 0.344095]
    layout_px: [270.879, 364.182]
    yaw: 1.570796
    name: Cubicle B05
    region_world: [6.353192, 3.167089, 8.395074, 4.899602]
  B06:
    world: [12.331289, 3.708346]
    slam: [-11.089643, -2.511699]
    layout_px: [441.725, 364.182]
    yaw: 1.570796
    name: Cubicle B06
    region_world: [11.310348, 3.167089, 13.35223, 4.899602]
  B07:
    world: [14.433171, 3.708346]
    slam: [-12.807685, -3.722583]
    layout_px: [514.165, 364.182]
    yaw: 1.570796
    name: Cubicle B07
    region_world: [13.41223, 3.167089, 15.454112, 4.899602]
  B08:
    world: [16.535053, 3.708346]
    slam: [-14.525726, -4.933467]
    layout_px: [586.606, 364.182]
    yaw: 1.570796
    name: Cubicle B08
    region_world: [15.514112, 3.167089, 17.555994, 4.899602]
  B09:
    world: [3.170369, 6.150859]
    slam: [-2.194545, 0.769394]
    layout_px: [125.998, 288.642]
    yaw: -1.570796
    name: Cubicle B09
    region_world: [2.149428, 4.959602, 4.19131, 6.692116]
  B10:
    world: [5.272251, 6.150859]
    slam: [-3.912587, -0.44149]
    layout_px: [198.438, 288.642]
    yaw: -1.570796
    name: Cubicle B10
    region_world: [4.25131, 4.959602, 6.293192, 6.692116]
  B11:
    world: [7.374133, 6.150859]
    slam: [-5.630629, -1.652373]
    layout_px: [270.879, 288.642]
    yaw: -1.570796
    name: Cubicle B11
    region_world: [6.353192, 4.959602, 8.395074, 6.692116]
  B12:
    world: [12.331289, 6.150859]
    slam: [-9.682523, -4.508167]
    layout_px: [441.725, 288.642]
    yaw: -1.570796
    name: Cubicle B12
    region_world: [11.310348, 4.959602, 13.35223, 6.692116]
  B13:
    world: [14.433171, 6.150859]
    slam: [-11.400564, -5.719051]
    layout_px: [514.165, 288.642]
    yaw: -1.570796
    name: Cubicle B13
    region_world: [13.41223, 4.959602, 15.454112, 6.692116]
  B14:
    world: [16.535053, 6.150859]
    slam: [-13.118606, -6.929935]
    layout_px: [586.606, 288.642]
    yaw: -1.570796
    name: Cubicle B14
    region_world: [15.514112, 4.959602, 17.555994, 6.692116]
  TB:
    world: [15.484112, 1.55]
    slam: [-14.910118, -2.56383]
    layout_px: [550.385, 430.933]
    yaw: -1.570796
    name: Test bench
    region_world: [13.38223, 0.15, 17.585994, 1.912513]
corners:
- world: [4.631333, 11.21308]
  slam: [-0.472391, -4.210032]
  layout_px: [176.349, 132.082]
  kind: wall
- world: [4.751333, 11.21308]
  slam: [-0.570477, -4.279164]
  layout_px: [180.485, 132.082]
  kind: wall
- world: [10.084375, 11.21308]
  slam: [-4.929613, -7.351503]
  layout_px: [364.286, 132.082]
  kind: wall
- world: [10.204375, 11.21308]
  slam: [-5.027699, -7.420634]
  layout_px: [368.422, 132.082]
  kind: wall
- world: [6.21792, 12.986002]
  slam: [-0.747868, -6.573212]
  layout_px: [231.03, 77.251]
  kind: table
- world: [8.617788, 12.986002]
  slam: [-2.709479, -7.955765]
  layout_px: [313.741, 77.251]
  kind: table
- world: [14.675713, 11.21308]
  slam: [-8.682493, -9.99655]
  layout_px: [522.524, 132.082]
  kind: wall
- world: [14.795713, 11.21308]
  slam: [-8.780579, -10.065682]
  layout_px: [526.66, 132.082]
  kind: wall
- world: [10.404375, 14.15]
  slam: [-3.49923, -9.93644]
  layout_px: [375.314, 41.252]
  kind: desk
- world: [11.804375, 14.15]
  slam: [-4.643566, -10.742973]
  layout_px: [423.565, 41.252]
  kind: desk
- world: [11.804375, 14.85]
  slam: [-4.240299, -11.315141]
  layout_px: [423.565, 19.603]
  kind: desk
- world: [13.075713, 14.15]
  slam: [-5.682736, -11.475385]
  layout_px: [467.381, 41.252]
  kind: desk
- world: [14.475713, 14.15]
  slam: [-6.827071, -12.281918]
  layout_px: [515.631, 41.252]
  kind: desk
- world: [13.075713, 14.85]
  slam: [-5.279469, -12.047553]
  layout_px: [467.381, 19.603]
  kind: desk
- world: [3.292862, 11.09308]
  slam: [0.55252, -3.34086]
  layout_px: [130.219, 135.793]
  kind: wall
- world: [3.292862, 11.21308]
  slam: [0.621652, -3.438946]
  layout_px: [130.219, 132.082]
  kind: wall
- world: [4.192862, 11.09308]
  slam: [-0.183124, -3.859345]
  layout_px: [161.237, 135.793]
  kind: wall
- world: [7.425342, 11.09308]
  slam: [-2.825296, -5.721561]
  layout_px: [272.643, 135.793]
  kind: wall
- world: [7.425342, 11.21308]
  slam: [-2.756165, -5.819647]
  layout_px: [272.643, 132.082]
  kind: wall
- world: [4.192862, 11.21308]
  slam: [-0.113993, -3.957431]
  layout_px: [161.237, 132.082]
  kind: wall
- world: [8.325342, 11.09308]
  slam: [-3.560941, -6.240046]
  layout_px: [303.662, 135.793]
  kind: wall
- world: [10.970088, 11.09308]
  slam: [-5.722711, -7.763672]
  layout_px: [394.812, 135.793]
  kind: wall
- world: [10.970088, 11.21308]
  slam: [-5.65358, -7.861758]
  layout_px: [394.812, 132.082]
  kind: wall
- world: [8.325342, 11.21308]
  slam: [-3.491809, -6.338132]
  layout_px: [303.662, 132.082]
  kind: wall
- world: [11.870088, 11.09308]
  slam: [-6.458355, -8.282157]
  layout_px: [425.83, 135.793]
  kind: wall
- world: [16.931902, 11.09308]
  slam: [-10.595794, -11.198243]
  layout_px: [600.283, 135.793]
  kind: wall
- world: [16.931902, 11.21308]
  slam: [-10.526662, -11.296329]
  layout_px: [600.283, 132.082]
  kind: wall
- world: [11.870088, 11.21308]
  slam: [-6.389224, -8.380243]
  layout_px: [425.83, 132.082]
  kind: wall
- world: [17.831902, 11.09308]
  slam: [-11.331438, -11.716729]
  layout_px: [631.301, 135.793]
  kind: wall
- world: [17.831902, 11.21308]
  slam: [-11.262307, -11.814815]
  layout_px: [631.301, 132.082]
  kind: wall
- world: [3.579894, 9.403051]
  slam: [-0.655712, -2.124816]
  layout_px: [140.112, 188.061]
  kind: wall
- world: [3.579894, 9.523051]
  slam: [-0.586581, -2.222902]
  layout_px: [140.112, 184.35]
  kind: wall
- world: [4.979894, 9.403051]
  slam: [-1.800048, -2.93135]
  layout_px: [188.362, 188.061]
  kind: wall
- world: [8.733503, 9.403051]
  slam: [-4.868183, -5.093785]
  layout_px: [317.729, 188.061]
  kind: wall
- world: [8.733503, 9.523051]
  slam: [-4.799051, -5.191871]
  layout_px: [317.729, 184.35]
  kind: wall
- world: [4.979894, 9.523051]
  slam: [-1.730917, -3.029435]
  layout_px: [188.362, 184.35]
  kind: wall
- world: [10.133503, 9.403051]
  slam: [-6.012518, -5.900318]
  layout_px: [365.979, 188.061]
  kind: wall
- world: [15.301457, 9.403051]
  slam: [-10.236714, -8.877551]
  layout_px: [544.09, 188.061]
  kind: wall
- world: [15.301457, 9.523051]
  slam: [-10.167583, -8.975637]
  layout_px: [544.09, 184.35]
  kind: wall
- world: [10.133503, 9.523051]
  slam: [-5.943387, -5.998404]
  layout_px: [365.979, 184.35]
  kind: wall
- world: [16.701457, 9.403051]
  slam: [-11.38105, -9.684084]
  layout_px: [592.341, 188.061]
  kind: wall
- world: [16.701457, 9.523051]
  slam: [-11.311919, -9.78217]
  layout_px: [592.341, 184.35]
  kind: wall
- world: [2.089428, 0.15]
  slam: [-4.768069, 6.297117]
  layout_px: [88.744, 474.231]
  kind: partition
- world: [2.149428, 1.912513]
  slam: [-3.801736, 4.821903]
  layout_px: [90.811, 419.722]
  kind: partition
- world: [2.089428, 1.912513]
  slam: [-3.752693, 4.856469]
  layout_px: [88.744, 419.722]
  kind: partition
- world: [4.25131, 1.912513]
  slam: [-5.519778, 3.61102]
  layout_px: [163.252, 419.722]
  kind: partition
- world: [4.19131, 1.912513]
  slam: [-5.470735, 3.645585]
  layout_px: [161.184, 419.722]
  kind: partition
- world: [4.19131, 0.8]
  slam: [-6.111649, 4.554934]
  layout_px: [161.184, 454.129]
  kind: desk
- world: [2.149428, 0.8]
  slam: [-4.44265, 5.731253]
  layout_px: [90.811, 454.129]
  kind: desk
- world: [6.353192, 1.912513]
  slam: [-7.23782, 2.400136]
  layout_px: [235.692, 419.722]
  kind: partition
- world: [6.293192, 1.912513]
  slam: [-7.188777, 2.434701]
  layout_px: [233.624, 419.722]
  kind: partition
- world: [6.293192, 0.8]
  slam: [-7.82969, 3.344051]
  layout_px: [233.624, 454.129]
  kind: desk
- world: [4.25131, 0.8]
  slam: [-6.160692, 4.520369]
  layout_px: [163.252, 454.129]
  kind: desk
- world: [8.455074, 0.15]
  slam: [-9.971237, 2.6299]
  layout_px: [308.133, 474.231]
  kind: partition
- world: [8.455074, 1.912513]
  slam: [-8.955862, 1.189252]
  layout_px: [308.133, 419.722]
  kind: partition
- world: [8.395074, 1.912513]
  slam: [-8.906819, 1.223818]
  layout_px: [306.065, 419.722]
  kind: partition
- world: [8.395074, 0.8]
  slam: [-9.547732, 2.133167]
  layout_px: [306.065, 454.129]
  kind: desk
- world: [6.353192, 0.8]
  slam: [-7.878733, 3.309485]
  layout_px: [235.692, 454.129]
  kind: desk
- world: [11.250348, 0.15]
  slam: [-12.256046, 1.019556]
  layout_px: [404.471, 474.231]
  kind: partition
- world: [11.310348, 1.912513]
  slam: [-11.289713, -0.455658]
  layout_px: [406.538, 419.722]
  kind: partition
- world: [11.250348, 1.912513]
  slam: [-11.24067, -0.421092]
  layout_px: [404.471, 419.722]
  kind: partition
- world: [13.41223, 1.912513]
  slam: [-13.007755, -1.666542]
  layout_px: [478.979, 419.722]
  kind: partition
- world: [13.35223, 1.912513]
  slam: [-12.958712, -1.631976]
  layout_px: [476.911, 419.722]
  kind: partition
- world: [13.35223, 0.8]
  slam: [-13.599626, -0.722627]
  layout_px: [476.911, 454.129]
  kind: desk
- world: [11.310348, 0.8]
  slam: [-11.930627, 0.453691]
  layout_px: [406.538, 454.129]
  kind: desk
- world: [2.089428, 3.167089]
  slam: [-3.029939, 3.831001]
  layout_px: [88.744, 380.922]
  kind: partition
- world: [2.149428, 3.167089]
  slam: [-3.078981, 3.796435]
  layout_px: [90.811, 380.922]
  kind: partition
- world: [4.19131, 3.167089]
  slam: [-4.74798, 2.620117]
  layout_px: [161.184, 380.922]
  kind: partition
- world: [4.25131, 3.167089]
  slam: [-4.797023, 2.585551]
  layout_px: [163.252, 380.922]
  kind: partition
- world: [2.149428, 4.249602]
  slam: [-2.455351, 2.911608]
  layout_px: [90.811, 347.443]
  kind: desk
- world: [4.19131, 4.249602]
  slam: [-4.12435, 1.735289]
  layout_px: [161.184, 347.443]
  kind: desk
- world: [6.293192, 3.167089]
  slam: [-6.466022, 1.409233]
  layout_px: [233.624, 380.922]
  kind: partition
- world: [6.353192, 3.167089]
  slam: [-6.515065, 1.374668]
  layout_px: [235.692, 380.922]
  kind: partition
- world: [4.25131, 4.249602]
  slam: [-4.173393, 1.700724]
  layout_px: [163.252, 347.443]
  kind: desk
- world: [6.293192, 4.249602]
  slam: [-5.842391, 0.524406]
  layout_px: [233.624, 347.443]
  kind: desk
- world: [8.395074, 3.167089]
  slam: [-8.184064, 0.198349]
  layout_px: [306.065, 380.922]
  kind: partition
- world: [8.455074, 3.167089]
  slam: [-8.233107, 0.163784]
  layout_px: [308.133, 380.922]
  kind: partition
- world: [6.353192, 4.249602]
  slam: [-5.891434, 0.48984]
  layout_px: [235.692, 347.443]
  kind: desk
- world: [8.395074, 4.249602]
  slam: [-7.560433, -0.686478]
  layout_px: [306.065, 347.443]
  kind: desk
- world: [11.250348, 3.167089]
  slam: [-10.517916, -1.44656]
  layout_px: [404.471, 380.922]
  kind: partition
- world: [11.310348, 3.167089]
  slam: [-10.566959, -1.481126]
  layout_px: [406.538, 380.922]
  kind: partition
- world: [13.35223, 3.167089]
  slam: [-12.235958, -2.657444]
  layout_px: [476.911, 380.922]
  kind: partition
- world: [13.41223, 3.167089]
  slam: [-12.285, -2.69201]
  layout_px: [478.979, 380.922]
  kind: partition
- world: [11.310348, 4.249602]
  slam: [-9.943328, -2.365954]
  layout_px: [406.538, 347.443]
  kind: desk
- world: [13.35223, 4.249602]
  slam: [-11.612327, -3.542272]
  layout_px: [476.911, 347.443]
  kind: desk
- world: [15.454112, 3.167089]
  slam: [-13.953999, -3.868328]
  layout_px: [549.351, 380.922]
  kind: partition
- world: [15.514112, 3.167089]
  slam: [-14.003042, -3.902894]
  layout_px: [551.419, 380.922]
  kind: partition
- world: [13.41223, 4.249602]
  slam: [-11.66137, -3.576838]
  layout_px: [478.979, 347.443]
  kind: desk
- world: [15.454112, 4.249602]
  slam: [-13.330369, -4.753156]
  layout_px: [549.351, 347.443]
  kind: desk
- world: [17.555994, 3.167089]
  slam: [-15.672041, -5.079212]
  layout_px: [621.792, 380.922]
  kind: partition
- world: [17.615994, 3.167089]
  slam: [-15.721084, -5.113778]
  layout_px: [623.86, 380.922]
  kind: partition
- world: [15.514112, 4.249602]
  slam: [-13.379412, -4.787721]
  layout_px: [551.419, 347.443]
  kind: desk
- world: [17.555994, 4.249602]
  slam: [-15.04841, -5.96404]
  layout_px: [621.792, 347.443]
  kind: desk
- world: [2.149428, 6.692116]
  slam: [-1.048231, 0.915139]
  layout_px: [90.811, 271.903]
  kind: partition
- world: [2.089428, 6.692116]
  slam: [-0.999188, 0.949705]
  layout_px: [88.744, 271.903]
  kind: partition
- world: [4.25131, 6.692116]
  slam: [-2.766272, -0.295744]
  layout_px: [163.252, 271.903]
  kind: partition
- world: [4.19131, 6.692116]
  slam: [-2.71723, -0.261179]
  layout_px: [161.184, 271.903]
  kind: partition
- world: [4.19131, 5.609602]
  slam: [-3.34086, 0.623649]
  layout_px: [161.184, 305.382]
  kind: desk
- world: [2.149428, 5.609602]
  slam: [-1.671861, 1.799967]
  layout_px: [90.811, 305.382]
  kind: desk
- world: [6.353192, 6.692116]
  slam: [-4.484314, -1.506628]
  layout_px: [235.692, 271.903]
  kind: partition
- world: [6.293192, 6.692116]
  slam: [-4.435271, -1.472063]
  layout_px: [233.624, 271.903]
  kind: partition
- world: [6.293192, 5.609602]
  slam: [-5.058902, -0.587235]
  layout_px: [233.624, 305.382]
  kind: desk
- world: [4.25131, 5.609602]
  slam: [-3.389903, 0.589083]
  layout_px: [163.252, 305.382]
  kind: desk
- world: [8.455074, 6.692116]
  slam: [-6.202356, -2.717512]
  layout_px: [308.133, 271.903]
  kind: partition
- world: [8.395074, 6.692116]
  slam: [-6.153313, -2.682946]
  layout_px: [306.065, 271.903]
  kind: partition
- world: [8.395074, 5.609602]
  slam: [-6.776944, -1.798119]
  layout_px: [306.065, 305.382]
  kind: desk
- world: [6.353192, 5.609602]
  slam: [-5.107945, -0.621801]
  layout_px: [235.692, 305.382]
  kind: desk
- world: [11.310348, 6.692116]
  slam: [-8.536208, -4.362422]
  layout_px: [406.538, 271.903]
  kind: partition
- world: [11.250348, 6.692116]
  slam: [-8.487165, -4.327856]
  layout_px: [404.471, 271.903]
  kind: partition
- world: [13.41223, 6.692116]
  slam: [-10.25425, -5.573306]
  layout_px: [478.979, 271.903]
  kind: partition
- world: [13.35223, 6.692116]
  slam: [-10.205207, -5.53874]
  layout_px: [476.911, 271.903]
  kind: partition
- world: [13.35223, 5.609602]
  slam: [-10.828837, -4.653912]
  layout_px: [476.911, 305.382]
  kind: desk
- world: [11.310348, 5.609602]
  slam: [-9.159839, -3.477594]
  layout_px: [406.538, 305.382]
  kind: desk
- world: [15.514112, 6.692116]
  slam: [-11.972291, -6.78419]
  layout_px: [551.419, 271.903]
  kind: partition
- world: [15.454112, 6.692116]
  slam: [-11.923249, -6.749624]
  layout_px: [549.351, 271.903]
  kind: partition
- world: [15.454112, 5.609602]
  slam: [-12.546879, -5.864796]
  layout_px: [549.351, 305.382]
  kind: desk
- world: [13.41223, 5.609602]
  slam: [-10.87788, -4.688478]
  layout_px: [478.979, 305.382]
  kind: desk
- world: [17.615994, 6.692116]
  slam: [-13.690333, -7.995073]
  layout_px: [623.86, 271.903]
  kind: partition
- world: [17.555994, 6.692116]
  slam: [-13.64129, -7.960508]
  layout_px: [621.792, 271.903]
  kind: partition
- world: [17.555994, 5.609602]
  slam: [-14.264921, -7.07568]
  layout_px: [621.792, 305.382]
  kind: desk
- world: [15.514112, 5.609602]
  slam: [-12.595922, -5.899362]
  layout_px: [551.419, 305.382]
  kind: desk
- world: [17.485994, 0.15]
  slam: [-17.352954, -2.572769]
  layout_px: [619.379, 474.231]
  kind: bench
- world: [17.485994, 0.95]
  slam: [-16.892078, -3.226675]
  layout_px: [619.379, 449.49]
  kind: bench
- world: [13.48223, 0.95]
  slam: [-13.619471, -0.920127]
  layout_px: [481.391, 449.49]
  kind: bench
- world: [0.15, 4.712038]
  slam: [-0.554646, 3.685482]
  layout_px: [21.902, 333.141]
  kind: pillar
- world: [0.585129, 4.712038]
  slam: [-0.910313, 3.434806]
  layout_px: [36.898, 333.141]
  kind: pillar
- world: [0.585129, 5.147167]
  slam: [-0.659637, 3.079139]
  layout_px: [36.898, 319.683]
  kind: pillar
- world: [19.414871, 4.712038]
  slam: [-16.301417, -7.412916]
  layout_px: [685.857, 333.141]
  kind: pillar
- world: [19.85, 4.712038]
  slam: [-16.657084, -7.663592]
  layout_px: [700.854, 333.141]
  kind: pillar
- world: [19.85, 5.147167]
  slam: [-16.406409, -8.019259]
  layout_px: [700.854, 319.683]
  kind: pillar
- world: [19.414871, 5.147167]
  slam: [-16.050742, -7.768583]
  layout_px: [685.857, 319.683]
  kind: pillar
slam_to_world: {x: 1.819830085, y: 8.04401535, yaw: 2.527649357505}
world_to_layout:
- [34.464559222, 0.0, 16.732279611]
- [0.0, -30.927130494, 478.870522663]
layout_scale_error: [0.033936777, -0.072186085]
layout_true_resolution: [0.029015314, 0.03233407]
layout_changes:
- kind: desk
  world_box: [18.25, 14.15, 19.65, 14.85]
  moved_m: [0.30681, -0.139287]
- kind: table
  world_box: [1.382367, 12.986002, 3.398967, 14.077078]
  moved_m: [0.108477, -0.489502]
- kind: desk
  world_box: [14.995713, 14.15, 16.395713, 14.85]
  moved_m: null
landmarks:
  1:
    world: [1.828, 8.048, 2.7]
    slam: [-0.004382, -0.007964]
    layout_px: [79.733, 229.969]
  2:
    world: [19.05, 10.308, 2.7]
    slam: [-12.779372, -11.776758]
    layout_px: [673.282, 160.074]
  3:
    world: [10.0, 2.54, 2.7]
    slam: [-9.857165, -0.213669]
    layout_px: [361.378, 400.316]
start_pose_world: [1.81983, 8.044015, 2.527649]
building_size: [20.0, 15.0]
slam_clock_t0: 1700000000.0
tour: {duration_s: 631.641, length_m: 118.599, scans_mapped: 1580, slam_poses: 12633, vlp_observations: 409}
slam_drift_max_m: 0.0276
slam_drift_max_yaw: 0.006101
generator: mapcal.synth 0.1.0
params: {seed: 49, width: 20.0, height: 15.0, landmarks: 3, layout_kind: floormap, resolution: 0.05, plan_resolution: 0.03,
  truth_resolution: 0.02, light_height: 2.7, view_radius: 0.6, vlp_sigma: 0.03, vlp_rate: 10.0, slam_rate: 20.0,
  scan_rate: 2.5, lidar_beams: 360, range_min: 0.12, range_max: 3.5, range_sigma: 0.01, drift_amplitude: 0.03}
