"""V2X object model shared by the vehicle OBU and the roadside RSU: objects and their message
conversions, and the struct-of-arrays object batches (:mod:`.batch`) the link and the fusion use."""
