"""hprl.codegen"""
