# A person's hand behind a 5 kN/m spring, met at 0.2 m/s, a 40 N force limit on the predicted force
mpic run contact_hand
# The same with the force held constant over the horizon (the paper's prediction)
mpic run contact_hand --set controller.contact.enabled=false
# Your own contact: a stiffer hand, faster, a different limit
mpic run contact_hand --set plant.obstacle.stiffness=10000 --set task.path.v_max=0.25 \
  --set controller.mpic.constraints.force_limit=[60,.inf,.inf]
