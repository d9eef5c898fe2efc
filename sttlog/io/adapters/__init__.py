"""Role adapters: one per (role, message type), each the fields to decode and the conversion
of the decoded columns into a role signal in the paper's frame.

:mod:`~sttlog.io.adapters.base` holds the shared records and helpers; one module per message
family (:mod:`~sttlog.io.adapters.ros`, :mod:`~sttlog.io.adapters.px4`) holds its adapters;
:mod:`~sttlog.io.adapters.registry` joins them in one explicit table.
"""
