mpic list                  # the built-in scenarios
mpic run rectangle_hri     # MPIC, plain IC and clipped IC on the HRI run: logs, summaries, figures in runs/
