// Placeholder: tests arrive with the file's owner.
