"""The algorithms floor: the polish QP, descent, greedy, the complex field, LNS, brute force.

Pure numerical code on instances and points; imports only the ground floor.
"""
