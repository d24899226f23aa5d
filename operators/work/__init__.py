"""The work behind the operators: one module per user task, each imported by its operators' ``execute``
(and the scene state's update callbacks) when it runs, so that registering the extension imports
neither these modules nor the core they use.  :mod:`.live` owns the slider path."""
