"""Skill: the hierarchical agent's skills, shared by the TaskSwitcher and the SkillFsm."""

import enum


class Skill(enum.IntEnum):
    HOME = 0
    HIT = 1
    PREPARE = 2
    DEFEND = 3
    COUNTER_ATTACK = 4
