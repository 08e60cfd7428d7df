"""What stands between a flight's sensors and its controller: the state the controller is handed as y.

``predicted.py``: the measurement carried forward over the sensors' latency and the controller's delay
(``compensate_latency``).
"""
