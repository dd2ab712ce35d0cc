"""twr.identify"""
