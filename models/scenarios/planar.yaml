# One 3-DoF planar arm at the home end (x < 0) of the table; frictionless mallet.
name: planar
robots:
  - kind: planar
    side: home
