"""What a robot at a pose would measure (ranges, bearings); returns data."""
