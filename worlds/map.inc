# map.inc - zenstage's building blocks for maps: floorplan, walls, door markers, zones.
#
# Modelled on Stage's worlds/map.inc (floorplan and zone keep Stage's values except where a
# comment says otherwise) plus three defines of our own used by the bundled worlds:
#   wall     a solid, sensed, view-blocking wall piece (pose = centre, size = extent)
#   marker   a thin coloured panel flush on a wall face, next to a door (blue = the target)
#   finish   a goal zone: the episode ends when a robot's centre enters its footprint
# Every length is in metres and every angle in degrees (Stage's defaults).
#
# zenstage extension used here: the model property `goal 1` (see finish below).

# A floorplan (usually a bitmap) around the whole world.
define floorplan model
(
  # sombre, sensible, artistic (Stage)
  color "gray30"

  # most maps will need a bounding box (Stage)
  boundary 1

  gui_nose 0
  gui_grid 0
  gui_move 0
  gui_outline 0
  gripper_return 0
  fiducial_return 0
  ranger_return 0.5

  # CHANGED from Stage: Stage's own map.inc sets obstacle_return 0, so in Stage a robot drives
  # straight through the walls of a floorplan built from it (rangers still see them). A map is
  # meant to stop robots, so here it does.
  obstacle_return 1
)

# One straight piece of wall. With no block given the body is Stage's default unit square,
# scaled to `size` and centred on `pose`, so a wall is written as
#   wall( pose [x_centre y_centre 0 0] size [length_x length_y height] )
define wall model
(
  color "gray30"
  obstacle_return 1    # robots bump into it (a stall and a collision)
  ranger_return 1      # sonar and IR see it
  blob_return 1        # opaque to blobfinders and cameras: a marker behind a wall is hidden
  gui_nose 0
  gui_grid 0
  gui_move 0
  gui_outline 0
  gripper_return 0
  fiducial_return 0
)

# A door marker: a thin coloured panel standing flush against the face of a wall, beside the
# door, on the side of the room the robot comes from. The wall behind it blocks every view
# from the room after the door, so a robot that tracks markers is drawn towards doors it has
# not yet passed and never back through one it has.
#
# Decision: obstacle_return 1. The panel is part of the wall (it sticks out only its
# thickness, 5 mm to 1 cm), and with obstacle_return 1 the surface a robot bumps into is the
# surface its sonar/IR report (ranger_return 1); with 0 a robot could push its body 1 cm into
# a panel that its rangers call solid. Since the panel lies flush on a wall it blocks nothing
# the wall does not already block.
define marker model
(
  color "blue"
  obstacle_return 1
  ranger_return 1
  blob_return 1        # what the blobfinder / camera is looking for
  gui_nose 0
  gui_grid 0
  gui_move 0
  gui_outline 0
  gripper_return 0
  fiducial_return 0
)

# Stage's zone, unchanged: a marked floor area that nothing bumps into or senses with rangers.
define zone model
(
  color "orange"
  size [ 4 4 0.01 ]

  gui_nose 0
  gui_grid 0
  gui_move 1
  gui_outline 0

  # insensible to collision and range sensors (Stage)
  obstacle_return 0
  ranger_return -1  # transparent to range sensors
)

# The finish of a task. zenstage extension `goal 1`: a model with goal 1 is a goal zone, and
# the episode ends (status "goal") as soon as a robot's centre (its pose point) enters the
# model's footprint, the `size` rectangle centred on its pose. Give it a size (and a pose)
# where it is used.
# `noblocks 1` (Stage's property): the zone is an area, not a body. Without it the model would
# get Stage's default block, which S3's re-placement (server/world.py) counts as an obstacle of
# the block carrying the zone, so no layout would ever have a reachable goal.
define finish zone
(
  color "green"
  goal 1
  noblocks 1
  obstacle_return 0    # drive into it freely
  ranger_return -1     # invisible to sonar and IR
  blob_return 0        # invisible to blobfinders (not a target; 1 cm tall, below any camera)
  size [ 1 1 0.01 ]
)
