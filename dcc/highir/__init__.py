"""dcc.highir"""
