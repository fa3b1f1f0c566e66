"""Independent plain-Python reference of docs/selection.md §2-§3, used to check the SQL build."""
