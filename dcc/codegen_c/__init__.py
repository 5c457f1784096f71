"""dcc.codegen_c"""
