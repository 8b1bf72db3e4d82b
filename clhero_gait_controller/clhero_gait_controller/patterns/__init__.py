"""The gait patterns shipped with clhero: registered name -> build(**robot_kwargs) -> ClheroRobot.

The one table of the shipped patterns: pattern_host runs them (gait_patterns) and gives each its
executable from here.
"""

from . import alternating_tripod, check_mode, lay_down, offset_setting, stand_up, step_climb, turn

PATTERNS = {module.PATTERN_NAME: module.build for module in (stand_up, lay_down, alternating_tripod, turn,
                                                           step_climb, check_mode, offset_setting)}
