"""dcc.lowir"""
