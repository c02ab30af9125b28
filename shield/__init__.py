"""hprl.shield"""
