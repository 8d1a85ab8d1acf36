"""The application layer: runs that put the lower layers together, beside :mod:`robotraj_gym.cli`.

* :mod:`~robotraj_gym.apps.figures`: the chapter's figures by name
  (``robotraj figure NAME``), each computed here (planners, robots, the
  simulator) and drawn by :mod:`robotraj_gym.plotting`;
* :mod:`~robotraj_gym.apps.sim_demo`: ``robotraj demo example-7.1`` and the
  executed moves of Fig. 7.10;
* :mod:`~robotraj_gym.apps.agent_demo`: ``robotraj demo agent``, a trained
  policy against the straight move;
* :mod:`~robotraj_gym.apps.training`: ``robotraj train``, training plus its
  learning-curve PNG;
* :mod:`~robotraj_gym.apps.slides`: ``robotraj demo via-points``,
  ``cartesian-hazards`` and ``servo-period``, GIFs for slides drawn by the
  lecture widgets (:mod:`robotraj_gym.widgets`).

Only this layer and the CLI combine the simulator, the envs, the agents and
matplotlib; nothing below imports it. Import the module you need (this
package imports none of them).
"""
