# logger: see README.md
