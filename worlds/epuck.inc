# epuck.inc - the e-puck (EPFL / GCtronic) as Webots models it, for zenstage.
#
# Webots flavour: the devices the transfer paper's epuck controller used in Webots,
#   diffwheels:0  SetSpeed(left, right) in psi/s (psi = 0.00683 rad, one wheel "step"), encoders
#   ranger:0      the 8 IR proximity sensors ps0..ps7, raw Webots values (0..4095, higher = closer)
#   camera:0      the 52 x 39 colour camera (the client finds blobs itself, as Weblobs did)
# Geometry and sensor values from Webots' E-puck.proto / E-puckDistanceSensor.proto (R2022b)
# and the transfer paper's Table 1. Lengths in metres, angles in degrees.
#
# zenstage extensions used here:
#   wheel_radius, axle_length, wheel_step, wheel_speed_max   (position) the diffwheels interface
#   lookup, reduce                                            (sensor) raw IR values with noise
#   floor_color, sky_color                                    (camera) the image background
#
# The e-puck has `stack_children 0`, so the poses of its sensors are heights above the floor,
# exactly Webots' translations (Stage would otherwise stand them on the 4.8 cm top).

# One IR proximity sensor (Webots: type "infra-red", aperture 0.1 rad, numberOfRays 1).
# zenstage extension `lookup [ distance value noise ... ]`: Webots' lookupTable. The distance
# (m) a ray measures becomes a raw value by linear interpolation, plus Gaussian noise of std
# noise * value; beyond 0.07 m the value is the last entry's, 67.19 (with its noise). `range`
# is the table's reach. One sample, so `reduce` (how several samples combine; "mean" is
# Webots' infra-red rule and the default with a lookup table) does not matter; it is stated so
# that raising `samples` keeps Webots' behaviour.
define epuck_ir_sensor sensor
(
  size [ 0.002 0.007 0.004 ]
  range [ 0 0.07 ]
  fov 5.7              # 0.1 rad
  samples 1
  reduce "mean"
  lookup [
    0      4095     0.002
    0.005  2133.33  0.003
    0.01   1465.73  0.007
    0.015  601.46   0.0406
    0.02   383.84   0.01472
    0.03   234.93   0.0241
    0.04   158.03   0.0287
    0.05   120      0.04225
    0.06   104.09   0.03065
    0.07   67.19    0.04897
  ]
  color_rgba [ 1 0 0 0.2 ]
)

# ps0..ps7 at Webots' positions, numbered clockwise from the front right as Webots does (the
# transfer paper reads 0-2 as right, 3-4 as rear, 5-7 as left). Headings are the sensors'
# yaw computed from the proto's axis-angle rotations. Webots has them 0.033 m above the floor;
# Stage puts a ray size.z/2 above its sensor's pose, so the poses say 0.031 (+ 0.002).
define epuck_ir ranger
(
  epuck_ir_sensor( pose [  0.030 -0.010 0.031  -17.2 ] )   # ps0 front right
  epuck_ir_sensor( pose [  0.022 -0.025 0.031  -45.9 ] )   # ps1
  epuck_ir_sensor( pose [  0.000 -0.031 0.031  -90.0 ] )   # ps2 right
  epuck_ir_sensor( pose [ -0.030 -0.015 0.031 -151.5 ] )   # ps3 rear right
  epuck_ir_sensor( pose [ -0.030  0.015 0.031  151.2 ] )   # ps4 rear left
  epuck_ir_sensor( pose [  0.000  0.031 0.031   90.0 ] )   # ps5 left
  epuck_ir_sensor( pose [  0.022  0.025 0.031   45.8 ] )   # ps6
  epuck_ir_sensor( pose [  0.030  0.010 0.031   17.1 ] )   # ps7 front left
)

# The camera: 52 x 39 pixels (the largest 4:3 image the e-puck's remote interface sends),
# horizontal fov 0.84 rad = 48.1 deg, vertical fov 37.0 deg from the 4:3 aspect
# (2 atan(tan(0.42) * 39/52)). Near clip 0.0055 m as Webots; far 2.0 m (chosen: Webots'
# default is unlimited; 2 m covers every room of the e-puck worlds, whose diagonals are < 1 m).
# Webots mounts it at x 0.03, z 0.028, looking forward.
define epuck_camera camera
(
  size [ 0.005 0.01 0.002 ]
  resolution [ 52 39 ]
  fov [ 48.1 37.0 ]
  range [ 0.0055 2.0 ]
  pantilt [ 0 0 ]
  floor_color "gray80"   # zenstage: what rays that reach the floor show
  sky_color "white"      # zenstage: what rays that leave over the walls show
)

define epuck position
(
  # Table 1: circular, 7 cm across, 4.8 cm high, 0.15 kg. A 16-sided polygon of radius 3.5 cm.
  size [ 0.07 0.07 0.048 ]
  origin [ 0 0 0 0 ]
  mass 0.15
  color "red"
  block
  (
    points 16
    point[0]  [  0.03500  0.00000 ]
    point[1]  [  0.03234  0.01339 ]
    point[2]  [  0.02475  0.02475 ]
    point[3]  [  0.01339  0.03234 ]
    point[4]  [  0.00000  0.03500 ]
    point[5]  [ -0.01339  0.03234 ]
    point[6]  [ -0.02475  0.02475 ]
    point[7]  [ -0.03234  0.01339 ]
    point[8]  [ -0.03500  0.00000 ]
    point[9]  [ -0.03234 -0.01339 ]
    point[10] [ -0.02475 -0.02475 ]
    point[11] [ -0.01339 -0.03234 ]
    point[12] [  0.00000 -0.03500 ]
    point[13] [  0.01339 -0.03234 ]
    point[14] [  0.02475 -0.02475 ]
    point[15] [  0.03234 -0.01339 ]
    z [ 0 0.048 ]
  )
  stack_children 0     # sensor poses below are heights above the floor (Webots' frame)

  drive "diff"
  gui_nose 1
  obstacle_return 1
  ranger_return 1      # other robots' IR and sonar see it
  blob_return 1
  fiducial_return 1
  localization "gps"
  localization_origin [ 0 0 0 0 ]

  # zenstage diffwheels (the Webots DifferentialWheels SetSpeed(left, right) in psi/s):
  # wheel radius 2.05 cm and axle 5.2 cm (Table 1, Webots docs); one step psi = 0.00683 rad as
  # the transfer paper defines its speed unit (Webots' own encoder step is 2 pi/1000 =
  # 0.00628 rad; the paper's genomes are in psi, so psi it is); at most 1000 psi/s per wheel.
  wheel_radius 0.0205
  axle_length 0.052
  wheel_step 0.00683
  wheel_speed_max 1000

  # Loose enough never to bind: 1000 psi/s is 0.140 m/s straight and 308.5 deg/s on the spot
  # (Stage's default would cap the turn at 90 deg/s).
  velocity_bounds [ -0.15 0.15 0 0 0 0 -320 320 ]

  epuck_ir( pose [ 0 0 0 0 ] )                  # ranger:0
  epuck_camera( pose [ 0.03 0 0.028 0 ] )       # camera:0
)
