"""Skill: the hierarchical agent's skills, shared by the TaskSwitcher and the SkillFsm."""

import enum


class Skill(enum.IntEnum):
    HOME = 0
    HIT = 1
    PREPARE = 2
    DEFEND = 3
    COUNTER_ATTACK = 4
    # Waits in front of our goal on the puck's line while the puck is the opponent's, where SPEC
    # section 11's rules send the arm home (an option of the switcher, off in every shipped agent)
    GUARD = 5
