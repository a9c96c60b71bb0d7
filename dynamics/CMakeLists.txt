# dynamics: see README.md
