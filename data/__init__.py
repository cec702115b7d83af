"""Built-in scenarios and reference data (installed as the package ``ssa.data``)."""
