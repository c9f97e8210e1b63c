"""graspless.robots: finger and pusher models (Pinocchio), scenes and contact geometry (coal).

Arrives with the robots-and-scenes issue.
"""
