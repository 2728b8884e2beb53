# Size of a radar object as the ARS408-21 estimates it (frame 0x60D Obj_3_Extended): the paper's
# "object dimensions" message (height / width, float32). 0 where the radar sent no 0x60D frame.

# Length [m] along the object's orientation (Obj_Length, 0.2 m resolution).
float32 length
# Width [m] across the object's orientation (Obj_Width, 0.2 m resolution).
float32 width
# Height [m]. The ARS408-21 measures no elevation, so this is always 0 (unknown); kept so that
# radars that do measure it fit the same message.
float32 height
