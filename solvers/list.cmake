# One line per solver (folder name; '+' not allowed in folder names).
