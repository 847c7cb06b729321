"""From simulation to a robot: the policy bundle, its server and clients (docs/bundle.md, docs/protocol.md).

* :mod:`~stiffrl.deploy.protocol` — the wire protocol: pure encoders and frame parser.
* :mod:`~stiffrl.deploy.bundle` — read and verify a bundle; run its ONNX network (onnxruntime).
* :mod:`~stiffrl.experiments.export` — ``stiffrl export``: policy file → bundle (torch, onnx).
* :mod:`~stiffrl.deploy.server` — ``stiffrl serve``: the bundle behind a TCP port.
* :mod:`~stiffrl.deploy.client` — the Python client.
* :mod:`~stiffrl.deploy.policy` — ``--policy tcp://HOST:PORT``: the controller in the loop, with its watchdog.

The serving side (protocol, bundle, server, client) imports neither torch nor pybullet.
"""
