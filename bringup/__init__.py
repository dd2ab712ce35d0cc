"""Bring-up: a new robot from its first flash to balancing.

:mod:`.check` walks the bring-up step by step, each with a verdict and the
setting that fixes a failure (``twr check``); :mod:`.flash` writes an image with the
programmer present (``twr flash``), after checking the image is the robot's.  The settings
themselves go over the link (:mod:`twr.link.config`, ``twr config``).
"""
