"""Reading files: the one strict TOML reader (:mod:`jaxbeam.io.toml`) every file format uses. No JAX here."""
