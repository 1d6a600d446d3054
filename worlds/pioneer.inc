# pioneer.inc - ActivMedia / MobileRobots Pioneer robots for zenstage.
#
# Two parts:
#  1. Stage's own names (worlds/pioneer.inc of rtv/Stage 4.3) with Stage's values, so that a
#     Stage world which says `pioneer2dx(...)` or `pioneer3dx(...)` behaves the same here.
#  2. `p3dx`, the robot of the bundled worlds: the virtual Pioneer P3-DX of Whitbrook, Aickelin
#     and Garibaldi (the transfer paper, Table 1): a 0.44 x 0.38 x 0.22 m octagon, Stage's p3dx
#     sonar ring (16 transducers) and a blobfinder like the Canon VC-C4 camera + Player's blob
#     finder. Player flavour: position2d:0 (SetSpeed(v, w)), ranger:0 (the sonars, metres),
#     blobfinder:0. It derives from Stage's pioneer_base (colour, diff drive, gps,
#     velocity_bounds [-0.5 0.5 0 0 0 0 -90 90]), so it comes second.
#
# Lengths in metres, angles in degrees. zenstage extension used: the sensor property
# `reduce` (how the samples of one sensor become its single reading; see p3dx_sonar_sensor).
#
# No wheel_radius / axle_length here on purpose: those give a model zenstage's diffwheels
# interface (the e-puck's Webots-style SetSpeed(left, right)); the paper's Pioneer is driven
# through Position2d SetSpeed(v, w), and its wheel radius (0.095 m) and axle (0.33 m) enter
# only the client's speed conversion (transfer paper, eq. 2).

# ===========================================================================================
# 1. Stage's names, Stage's values (rtv/Stage worlds/pioneer.inc)
# ===========================================================================================

# ---- Pioneer 2DX sonar --------------------------------------------------------------------
define p2dxsonar sensor
(
  size [ 0.01 0.05 0.01 ]
  range [ 0 5.0 ]
  fov 15
  samples 1
)

define p2dx_sonar ranger
(
  p2dxsonar( pose [  0.075  0.130 0   90 ] )
  p2dxsonar( pose [  0.115  0.115 0   50 ] )
  p2dxsonar( pose [  0.150  0.080 0   30 ] )
  p2dxsonar( pose [  0.170  0.025 0   10 ] )
  p2dxsonar( pose [  0.170 -0.025 0  -10 ] )
  p2dxsonar( pose [  0.150 -0.080 0  -30 ] )
  p2dxsonar( pose [  0.115 -0.115 0  -50 ] )
  p2dxsonar( pose [  0.075 -0.130 0  -90 ] )
  p2dxsonar( pose [ -0.155 -0.130 0  -90 ] )
  p2dxsonar( pose [ -0.195 -0.115 0 -130 ] )
  p2dxsonar( pose [ -0.230 -0.080 0 -150 ] )
  p2dxsonar( pose [ -0.250 -0.025 0 -170 ] )
  p2dxsonar( pose [ -0.250  0.025 0  170 ] )
  p2dxsonar( pose [ -0.230  0.080 0  150 ] )
  p2dxsonar( pose [ -0.195  0.115 0  130 ] )
  p2dxsonar( pose [ -0.155  0.130 0   90 ] )
)

define p2dx_sonar_front ranger
(
  p2dxsonar( pose [  0.075  0.130 0   90 ] )
  p2dxsonar( pose [  0.115  0.115 0   50 ] )
  p2dxsonar( pose [  0.150  0.080 0   30 ] )
  p2dxsonar( pose [  0.170  0.025 0   10 ] )
  p2dxsonar( pose [  0.170 -0.025 0  -10 ] )
  p2dxsonar( pose [  0.150 -0.080 0  -30 ] )
  p2dxsonar( pose [  0.115 -0.115 0  -50 ] )
  p2dxsonar( pose [  0.075 -0.130 0  -90 ] )
)

# ---- Pioneer 3DX / 3AT sonar ----------------------------------------------------------------
# Stage's prototype, kept as Stage has it: `view [min max fov]` is not read by Stage 4 (nor by
# zenstage, which therefore warns "property [view] is defined but not used" wherever a
# pioneer3dx / pioneer3at is placed, as Stage does); the sensor runs with the defaults
# range [0 5], fov 0.1 rad, samples 1. Our p3dx below uses p3dx_sonar_sensor instead.
define p3dxsonar sensor
(
  size [ 0.01 0.04 ]
  view [ 0.1 5.0 30 ]  # min (m), max (m), field of view (deg) - ignored, see above
)

define p3dx_sonar ranger
(
  p3dxsonar( pose [  0.069  0.136 0   90 ] )
  p3dxsonar( pose [  0.114  0.119 0   50 ] )
  p3dxsonar( pose [  0.148  0.078 0   30 ] )
  p3dxsonar( pose [  0.166  0.027 0   10 ] )
  p3dxsonar( pose [  0.166 -0.027 0  -10 ] )
  p3dxsonar( pose [  0.148 -0.078 0  -30 ] )
  p3dxsonar( pose [  0.114 -0.119 0  -50 ] )
  p3dxsonar( pose [  0.069 -0.136 0  -90 ] )
  p3dxsonar( pose [ -0.157 -0.136 0  -90 ] )
  p3dxsonar( pose [ -0.203 -0.119 0 -130 ] )
  p3dxsonar( pose [ -0.237 -0.078 0 -150 ] )
  p3dxsonar( pose [ -0.255 -0.027 0 -170 ] )
  p3dxsonar( pose [ -0.255  0.027 0  170 ] )
  p3dxsonar( pose [ -0.237  0.078 0  150 ] )
  p3dxsonar( pose [ -0.103  0.119 0  130 ] )
  p3dxsonar( pose [ -0.157  0.136 0   90 ] )
)

define p3at_sonar ranger
(
  p3dxsonar( pose [  0.147  0.136 0   90 ] )
  p3dxsonar( pose [  0.193  0.119 0   50 ] )
  p3dxsonar( pose [  0.227  0.079 0   30 ] )
  p3dxsonar( pose [  0.245  0.027 0   10 ] )
  p3dxsonar( pose [  0.245 -0.027 0  -10 ] )
  p3dxsonar( pose [  0.227 -0.079 0  -30 ] )
  p3dxsonar( pose [  0.193 -0.119 0  -50 ] )
  p3dxsonar( pose [  0.147 -0.136 0  -90 ] )
  p3dxsonar( pose [ -0.144 -0.136 0  -90 ] )
  p3dxsonar( pose [ -0.189 -0.119 0 -130 ] )
  p3dxsonar( pose [ -0.223 -0.079 0 -150 ] )
  p3dxsonar( pose [ -0.241 -0.027 0 -170 ] )
  p3dxsonar( pose [ -0.241  0.027 0  170 ] )
  p3dxsonar( pose [ -0.223  0.079 0  150 ] )
  p3dxsonar( pose [ -0.189  0.119 0  130 ] )
  p3dxsonar( pose [ -0.144  0.136 0   90 ] )
)

# ---- bases ----------------------------------------------------------------------------------
define pioneer_base position
(
  color "red"                   # default colour
  drive "diff"                  # differential steering
  gui_nose 1                    # draw a nose so we can see which way it points
  obstacle_return 1             # can hit things
  ranger_return 0.5             # reflects sonar beams
  blob_return 1                 # seen by blobfinders
  fiducial_return 1             # seen as "1" by fiducial finders

  localization "gps"            # perfect global pose
  localization_origin [ 0 0 0 0 ]

  # four-DOF kinematic limits [ xmin xmax ymin ymax zmin zmax amin amax ] (m/s, deg/s)
  velocity_bounds [ -0.5 0.5 0 0 0 0 -90.0 90.0 ]
  acceleration_bounds [ -0.5 0.5 0 0 0 0 -90 90.0 ]
)

define pioneer2dx_base_no_sonar pioneer_base
(
  size [ 0.44 0.38 0.22 ]       # sizes from MobileRobots' web site
  origin [ -0.04 0 0 0 ]        # centre of rotation offset from the centre of area
  gui_nose 1
  mass 23.0
  drive "diff"
)

define pioneer2dx_base pioneer2dx_base_no_sonar
(
  p2dx_sonar( pose [ 0 0 -0.03 0 ] )
)

define pioneer2dx_base_front_sonar pioneer2dx_base_no_sonar
(
  p2dx_sonar_front( pose [ 0 0 -0.03 0 ] )
)

define pioneer2dx pioneer2dx_base
(
  block
  (
    points 8
    point[0] [ -0.2   0.12   ]
    point[1] [ -0.2  -0.12   ]
    point[2] [ -0.12 -0.2555 ]
    point[3] [  0.12 -0.2555 ]
    point[4] [  0.2  -0.12   ]
    point[5] [  0.2   0.12   ]
    point[6] [  0.12  0.2555 ]
    point[7] [ -0.12  0.2555 ]
    z [ 0 0.22 ]
  )
)

define pioneer2dx_front_sonar pioneer2dx_base_front_sonar
(
  block
  (
    points 8
    point[0] [ -0.2   0.12   ]
    point[1] [ -0.2  -0.12   ]
    point[2] [ -0.12 -0.2555 ]
    point[3] [  0.12 -0.2555 ]
    point[4] [  0.2  -0.12   ]
    point[5] [  0.2   0.12   ]
    point[6] [  0.12  0.2555 ]
    point[7] [ -0.12  0.2555 ]
    z [ 0 0.22 ]
  )
)

# A Pioneer 2 or 3 in standard configuration, with Stage's multi-block body (geometry from the
# Webots v5.3.0 manual, as Stage credits it)
define fancypioneer2dx pioneer2dx_base
(
  # main body
  block
  (
    points 8
    point[0] [ -0.185 -0.135 ]
    point[1] [  0.095 -0.135 ]
    point[2] [  0.11  -0.08  ]
    point[3] [  0.11   0.08  ]
    point[4] [  0.095  0.135 ]
    point[5] [ -0.185  0.135 ]
    point[6] [ -0.215  0.1   ]
    point[7] [ -0.215 -0.1   ]
    z [ 0.059 0.234 ]
  )
  # rear sonar case
  block
  (
    points 9
    point[0] [ -0.135  0.136 ]
    point[1] [ -0.185  0.136 ]
    point[2] [ -0.223  0.101 ]
    point[3] [ -0.248  0.054 ]
    point[4] [ -0.258  0     ]
    point[5] [ -0.248 -0.054 ]
    point[6] [ -0.223 -0.101 ]
    point[7] [ -0.185 -0.136 ]
    point[8] [ -0.135 -0.136 ]
    z [ 0.184 0.234 ]
  )
  # front sonar case
  block
  (
    points 9
    point[0] [ 0.046 -0.136 ]
    point[1] [ 0.096 -0.136 ]
    point[2] [ 0.134 -0.101 ]
    point[3] [ 0.159 -0.054 ]
    point[4] [ 0.168  0     ]
    point[5] [ 0.159  0.054 ]
    point[6] [ 0.134  0.101 ]
    point[7] [ 0.096  0.136 ]
    point[8] [ 0.046  0.136 ]
    z [ 0.184 0.234 ]
  )
  # left wheel
  block
  (
    points 4
    point[0] [  0.083  0.177 ]
    point[1] [ -0.083  0.177 ]
    point[2] [ -0.083  0.140 ]
    point[3] [  0.083  0.140 ]
    z [ 0 0.165 ]
  )
  # right wheel
  block
  (
    points 4
    point[0] [  0.083 -0.14  ]
    point[1] [ -0.083 -0.14  ]
    point[2] [ -0.083 -0.177 ]
    point[3] [  0.083 -0.177 ]
    z [ 0 0.165 ]
  )
  # castor
  block
  (
    points 4
    point[3] [ -0.2475  0.012 ]
    point[2] [ -0.1825  0.012 ]
    point[1] [ -0.1825 -0.012 ]
    point[0] [ -0.2475 -0.012 ]
    z [ 0 0.065 ]
  )
  # lid
  block
  (
    points 22
    point[21] [  0.174  0     ]
    point[20] [  0.166 -0.056 ]
    point[19] [  0.145 -0.107 ]
    point[18] [  0.112 -0.155 ]
    point[17] [  0.064 -0.190 ]
    point[16] [ -0.074 -0.190 ]
    point[15] [ -0.096 -0.160 ]
    point[14] [ -0.151 -0.160 ]
    point[13] [ -0.2   -0.155 ]
    point[12] [ -0.236 -0.107 ]
    point[11] [ -0.256 -0.056 ]
    point[10] [ -0.264  0     ]
    point[9]  [ -0.256  0.056 ]
    point[8]  [ -0.236  0.107 ]
    point[7]  [ -0.2    0.155 ]
    point[6]  [ -0.151  0.160 ]
    point[5]  [ -0.096  0.160 ]
    point[4]  [ -0.074  0.190 ]
    point[3]  [  0.064  0.190 ]
    point[2]  [  0.112  0.155 ]
    point[1]  [  0.145  0.107 ]
    point[0]  [  0.166  0.056 ]
    z [ 0.234 0.24 ]
  )
)

# The Pioneer 3DX in Stage's standard configuration (note: its sonars are p3dxsonar, see the
# comment there)
define pioneer3dx pioneer_base
(
  size [ 0.511 0.4 0.22 ]
  origin [ -0.04465 0.0 0.0 ]
  mass 23.0
  block
  (
    points 8
    point[0] [ -0.2   0.12   ]
    point[1] [ -0.2  -0.12   ]
    point[2] [ -0.12 -0.2555 ]
    point[3] [  0.12 -0.2555 ]
    point[4] [  0.2  -0.12   ]
    point[5] [  0.2   0.12   ]
    point[6] [  0.12  0.2555 ]
    point[7] [ -0.12  0.2555 ]
    z [ 0 0.22 ]
  )
  p3dx_sonar( pose [ 0 0 -0.03 0 ] )
)

# The Pioneer 3AT in Stage's standard configuration
define pioneer3at pioneer_base
(
  size [ 0.626 0.505 ]
  origin [ -0.04465 0.0 0.0 ]
  mass 40.0
  block
  (
    points 8
    point[0] [ -0.18    0.313 ]
    point[1] [  0.18    0.313 ]
    point[2] [  0.2525  0.18  ]
    point[3] [  0.2525 -0.18  ]
    point[4] [  0.18   -0.313 ]
    point[5] [ -0.18   -0.313 ]
    point[6] [ -0.2525 -0.18  ]
    point[7] [ -0.2525  0.18  ]
  )
  p3at_sonar( pose [ 0 0 -0.03 0 ] )
)

# ---- AmigoBot -------------------------------------------------------------------------------
define amigo_sonar ranger
(
  p2dxsonar( pose [  0.073  0.105 0   90 ] )
  p2dxsonar( pose [  0.130  0.078 0   41 ] )
  p2dxsonar( pose [  0.154  0.030 0   15 ] )
  p2dxsonar( pose [  0.154 -0.030 0  -15 ] )
  p2dxsonar( pose [  0.130 -0.078 0  -41 ] )
  p2dxsonar( pose [  0.073 -0.105 0  -90 ] )
  p2dxsonar( pose [ -0.146 -0.060 0 -145 ] )
  p2dxsonar( pose [ -0.146  0.060 0  145 ] )
)

define amigobot position
(
  size [ 0.330 0.280 0.25 ]
  origin [ 0 0 0 0 ]
  amigo_sonar( pose [ 0 0 -0.02 0 ] )
)

# ===========================================================================================
# 2. zenstage's P3-DX
# ===========================================================================================

# One P3-DX sonar transducer. Stage's p3dxsonar (below) carries its numbers in `view`, which
# Stage 4 never reads, so there a p3dx sonar silently runs with range [0 5] and fov 0.1 rad.
# Ours states them: 5 m range (Table 1: "15 cm to 5 m"; minimum 0 as Stage, which never
# applies range.min), a 15 degree cone sampled by 3 rays, the nearest echo reported.
define p3dx_sonar_sensor sensor
(
  size [ 0.01 0.04 0.01 ]
  range [ 0 5.0 ]
  fov 15
  samples 3
  reduce "nearest"     # zenstage: a sonar cone reports its nearest echo
  color_rgba [ 0 1 0 0.15 ]
)

# The 16 sonars at Stage's p3dx_sonar poses [x y z heading], indices 0..15 as Player numbers
# them (0-7 front, left to right; 8-15 rear, right to left). The transfer paper's antigen rule
# reads 4-9 as right, 10-13 as rear, 0-3 and 14-15 as left. Sonar 14 keeps Stage's
# [-0.103 0.119] (the mirror image of sonar 9 would be [-0.203 0.119]; an upstream typo kept
# so that our ring equals Stage's).
define p3dx_sonars ranger
(
  p3dx_sonar_sensor( pose [  0.069  0.136 0   90 ] )
  p3dx_sonar_sensor( pose [  0.114  0.119 0   50 ] )
  p3dx_sonar_sensor( pose [  0.148  0.078 0   30 ] )
  p3dx_sonar_sensor( pose [  0.166  0.027 0   10 ] )
  p3dx_sonar_sensor( pose [  0.166 -0.027 0  -10 ] )
  p3dx_sonar_sensor( pose [  0.148 -0.078 0  -30 ] )
  p3dx_sonar_sensor( pose [  0.114 -0.119 0  -50 ] )
  p3dx_sonar_sensor( pose [  0.069 -0.136 0  -90 ] )
  p3dx_sonar_sensor( pose [ -0.157 -0.136 0  -90 ] )
  p3dx_sonar_sensor( pose [ -0.203 -0.119 0 -130 ] )
  p3dx_sonar_sensor( pose [ -0.237 -0.078 0 -150 ] )
  p3dx_sonar_sensor( pose [ -0.255 -0.027 0 -170 ] )
  p3dx_sonar_sensor( pose [ -0.255  0.027 0  170 ] )
  p3dx_sonar_sensor( pose [ -0.237  0.078 0  150 ] )
  p3dx_sonar_sensor( pose [ -0.103  0.119 0  130 ] )
  p3dx_sonar_sensor( pose [ -0.157  0.136 0   90 ] )
)

# The Canon VC-C4 with Player's blob finder: Stage's blobfinder defaults (80 x 60 image, 12 m,
# 60 degree field of view) tracking one colour channel, blue: the door markers of S1/S2 and
# the block of S3 are all blue, as the paper's target is. Add channels here (colors_count and
# colors must agree) if a world uses markers of other colours.
define p3dx_blobfinder blobfinder
(
  colors_count 1
  colors [ "blue" ]
  image [ 80 60 ]
  range 12
  fov 60
  pan 0
)

define p3dx pioneer_base
(
  # Table 1 of the transfer paper: 44 cm long, 38 cm wide, 22 cm high, octagonal, 9 kg
  size [ 0.44 0.38 0.22 ]
  # the centre of rotation sits 4 cm ahead of the centre of the body (as Stage's pioneer2dx)
  origin [ -0.04 0 0 0 ]
  mass 9.0

  # Stage's pioneer2dx octagon; zenstage (like Stage) scales a model's blocks to its size, so
  # this 0.40 x 0.511 outline becomes the 0.44 x 0.38 body.
  block
  (
    points 8
    point[0] [ -0.2   0.12   ]
    point[1] [ -0.2  -0.12   ]
    point[2] [ -0.12 -0.2555 ]
    point[3] [  0.12 -0.2555 ]
    point[4] [  0.2  -0.12   ]
    point[5] [  0.2   0.12   ]
    point[6] [  0.12  0.2555 ]
    point[7] [ -0.12  0.2555 ]
    z [ 0 0.22 ]
  )

  # ranger:0, dropped 3 cm into the body as Stage does (children stand on the body's top,
  # z 0.22, so the sonars sit at 0.19 m)
  p3dx_sonars( pose [ 0 0 -0.03 0 ] )

  # blobfinder:0, the camera on the front of the top plate
  p3dx_blobfinder( pose [ 0.12 0 0 0 ] )
)
