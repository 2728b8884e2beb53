"""V2X framework: object model shared by the vehicle OBU and the roadside RSU."""
