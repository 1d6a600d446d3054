# included by error_in_include.world
define box model
(
  size [1 1 1
)
