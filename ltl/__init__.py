"""hprl.ltl"""
