"""The gait patterns shipped with clhero, by registered name -> module (each has build() and main())."""

from . import alternating_tripod, check_mode, lay_down, offset_setting, stand_up, step_climb, turn

PATTERNS = {module.PATTERN_NAME: module for module in (stand_up, lay_down, alternating_tripod, turn, step_climb,
                                                     check_mode, offset_setting)}
