"""Independent numpy oracles (kernels, probes, the Fig. 2 ray caster) for dcc's tests."""
