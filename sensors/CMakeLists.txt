# sensors: see README.md
