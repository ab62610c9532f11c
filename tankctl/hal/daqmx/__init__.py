"""The rig through NI-DAQmx: the Rig backend and the thin driver adapter below it."""
