"""A tick-exact model of the FreeRTOS V7.6.0 kernel as configured for the AL5D board.

Laid out like the kernel sources, to be read side by side with them:

- :mod:`~al5d_fw.rtos.config`: FreeRTOSConfig.h.
- :mod:`~al5d_fw.rtos.list`: list.c (circular lists with a cursor).
- :mod:`~al5d_fw.rtos.tcb`: tskTCB and eTaskState.
- :mod:`~al5d_fw.rtos.tasks`: tasks.c (lists, scheduler, tick, task API, vTaskList).
- :mod:`~al5d_fw.rtos.queue`: queue.c (queues, semaphores, mutexes).
- :mod:`~al5d_fw.rtos.timers`: timers.c (software timers, "Tmr Svc").
- :mod:`~al5d_fw.rtos.heap`: heap_1.c, heap_2.c, heap_4.c.
- :mod:`~al5d_fw.rtos.kernel`: the ARM_CM3 port (PendSV, SysTick, interrupts, CPU time) and
  :class:`~al5d_fw.rtos.kernel.Kernel`, the entry point.
- :mod:`~al5d_fw.rtos.calls`, :mod:`~al5d_fw.rtos.trace`: how task code and trace sinks talk
  to the kernel; :mod:`~al5d_fw.rtos.observer`: the trace-macro hooks a run-time monitor
  implements (the board's health monitors, :mod:`al5d_fw.health`).

The real-kernel oracle's scenario format and its replay on the model (``al5d-fw rtos-replay``)
are :mod:`al5d_fw.oracle`, which sits above the kernel. ``al5d_fw.rtos.scenario`` and
``al5d_fw.rtos.replay`` are deprecated aliases of it, kept for one release.
"""
