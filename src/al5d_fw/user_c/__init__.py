"""The user's C in the emulated firmware and in the sweeps: build, child process, calls.

- :mod:`al5d_fw.user_c.build`: compiler discovery and the compile rules (crosscheck.h forced
  in, ``-ffp-contract=off``), shared with ``al5d-fw crosscheck``;
- :mod:`al5d_fw.user_c.worker`: the child process, the only place the user's library is
  loaded and called; :mod:`al5d_fw.user_c.calls` the firmware's calls in it (the port's
  kinematics on the user's routines), :mod:`al5d_fw.user_c.shared` the file both processes
  map (the routine running, the arrays of batched calls), :mod:`al5d_fw.user_c.names` the
  header's names;
- :mod:`al5d_fw.user_c.runtime`: the parent's side: failures
  (:class:`~al5d_fw.user_c.runtime.UserCodeError`) and the firmware's kinematics linked
  with the user's routines; :mod:`al5d_fw.user_c.child` the child's life and time budget
  (imported only for a configuration with C sources);
- :mod:`al5d_fw.user_c.options`: the ``--config`` / ``--c`` / ``--cc`` / ``--cflags`` /
  ``--c-timeout`` options of the commands.

Importing this package imports none of them (the command line's parser stays cheap).
"""
