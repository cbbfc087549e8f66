# The package's version: Raystream's (version.json at the repository root; the release test
# tests/release/test_versions.py checks that they agree).
__version__ = "0.2.0"
