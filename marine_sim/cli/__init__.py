"""Every ``marine-sim`` command: ``main`` parses the command line and dispatches to the
subcommand modules (``simulate``/``vehicles``/``check`` in :mod:`.main`, :mod:`.allocate`,
:mod:`.bench`, :mod:`.identify`, :mod:`.hardware` (``thruster-test``, ``hardware-check``),
:mod:`.hil`, :mod:`.sweep`); :mod:`.args` holds the shared argument types. Adapters only: each
calls the ROS-free layers below and turns their errors into a message and an exit status."""
