mpic campaign safety --episodes 1000 --out camp        # a local Ray instance on all cores; REPORT.md at the end
mpic campaign safety --episodes 1000 --out camp        # the same after a kill: finished episodes are skipped
mpic campaign stiffness_sweep --out sweep --workers 1  # in this process, without Ray (for a debugger)
mpic campaign my_spec.yaml --out c --address ray://head:10001   # on an existing Ray cluster
mpic campaign safety --out ff_off --set controller.wrench.joint_feedforward=false
mpic campaign replay camp --episode 17                 # episode 17 again from its seed: log, timeline, GIF
