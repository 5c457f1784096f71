"""dcc.midir"""
