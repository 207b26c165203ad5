"""Test oracles: slow, straightforward references that are not product.

Used by the tests and by ``railldv bench`` only (an import-linter contract keeps
every other module from importing them).
"""
