# One KUKA iiwa14 at the home end (x < 0) of the table.
name: iiwa
robots:
  - kind: iiwa
    side: home
