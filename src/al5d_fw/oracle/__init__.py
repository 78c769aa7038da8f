"""The real-kernel oracle (freertos-oracle/README.md): its recordings, replayed on the model.

- :mod:`~al5d_fw.oracle.scenario`: the scenario and recording format, loading and checking.
- :mod:`~al5d_fw.oracle.state`: what the ops of one run read and write (objects by name,
  variables).
- :mod:`~al5d_fw.oracle.ops`: the task and ISR ops, one handler each, and the tables that
  dispatch them.
- :mod:`~al5d_fw.oracle.replay`: the interpreter, :class:`~al5d_fw.oracle.replay.Replay`, and
  ``al5d-fw rtos-replay``.
- :mod:`~al5d_fw.oracle.compare`: comparing event lists as the oracle README says.

The package drives :mod:`al5d_fw.rtos` from above; the kernel never imports it.
"""
