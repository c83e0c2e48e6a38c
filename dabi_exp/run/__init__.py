"""The run loop: the pipeline of one job (record -> train -> evaluate -> table), its process, state and
threads, preemption, the sweep lock and the provenance a run records."""
