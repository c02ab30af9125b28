"""hprl.monitors"""
