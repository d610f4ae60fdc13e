"""Optimal trajectory generation for aerially towed cable systems (mothership, elastic cable, drogue) with GEKKO."""
