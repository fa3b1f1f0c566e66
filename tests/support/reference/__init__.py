"""Independent plain-Python reference of SPEC §2-§3, used to check the SQL build."""
