"""The examples: each folder NAME holds NAME.py, a script with main(argv), and often
NAME.ipynb.  They live at the repository root and install as the package data
`blockdem.examples` (pyproject.toml), so `blockdem example NAME` finds them from any folder.
"""
