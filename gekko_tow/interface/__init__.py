"""What users touch from outside Python: scenario files (TOML) and the ``gekko-tow`` command line."""
