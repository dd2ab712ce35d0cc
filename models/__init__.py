"""The thesis's physics, once: its constants today (:mod:`twr.models.constants`); the DC
motor, the pendulum, the kinematics and the laws join it as the layout issue moves them."""
