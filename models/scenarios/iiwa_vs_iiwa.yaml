# The tournament layout: two iiwa14s, one at each end of the table.
name: iiwa_vs_iiwa
robots:
  - kind: iiwa
    side: home
  - kind: iiwa
    side: away
