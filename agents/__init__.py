"""hprl.agents"""
