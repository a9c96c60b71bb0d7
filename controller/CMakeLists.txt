# controller: see README.md
