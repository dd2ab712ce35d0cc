"""twr.sim_devices"""
