"""The world model: floor plans and ray casting, shared by the simulator, the controllers and
the mapping (pure: no I/O; the room files are read by ``freewalk.logs.rooms``)."""
