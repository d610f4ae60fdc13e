"""Shipped model files (TOML); installed as the package data of gekko_tow.models."""
