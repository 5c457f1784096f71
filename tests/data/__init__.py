"""Tests of dcc.data: synthetic volumes, NRRD writing, PNG output and the CLI."""
