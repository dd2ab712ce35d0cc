"""twr.calibrate"""
