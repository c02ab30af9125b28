"""hprl.specs"""
