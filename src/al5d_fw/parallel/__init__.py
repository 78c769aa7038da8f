"""Independent pieces of work (sweep chunks, scenario runs) across processes and machines.

The portable part: a :class:`~al5d_fw.parallel.task.Task` names a picklable function and
its arguments; :func:`~al5d_fw.parallel.run.run_tasks` hands a list of tasks to a back end
and gives their results back in the tasks' order (so that a caller folding them gets the
serial run's result, whatever order they finished in), with a progress bar. The back ends:

- :class:`~al5d_fw.parallel.inprocess.InProcess`: one after the other, in this process;
- :class:`~al5d_fw.parallel.processes.ProcessPool`: ``--jobs N`` worker processes
  (``python -m al5d_fw.parallel.worker``);
- :class:`~al5d_fw.parallel.dask_cluster.DaskCluster`: a dask.distributed cluster
  (``--dask tcp://HOST:PORT`` or ``--dask local``; the optional extra ``al5d-fw[dask]``).

A worker that crashes or is lost while running a task is replaced and the task runs once
more; lost a second time, the run fails with :class:`~al5d_fw.parallel.task.WorkerLostError`
naming the task. An exception the task raises is the run's, as in the serial run.
"""
