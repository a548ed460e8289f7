# Two 3-DoF planar arms, one at each end of the table.
name: planar_vs_planar
robots:
  - kind: planar
    side: home
  - kind: planar
    side: away
