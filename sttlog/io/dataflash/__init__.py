"""ArduPilot DataFlash logs (.bin): the message index and formats from pymavlink's DFReader,
the records of each message type decoded at once with numpy (:mod:`.records`), topics and
decoding for the reader (:mod:`.source`), the rudder servo from the log's parameters
(:mod:`.servo`), the default message per role (:mod:`.roles`), GPS time (:mod:`.clock`).

Importing this package loads nothing heavy: pymavlink is imported where a log is opened.
"""
