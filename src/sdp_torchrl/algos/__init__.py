"""What each human-in-the-loop method adds to the shared loop (``sdp_torchrl.loop``)."""

from sdp_torchrl.algos._state_entropy import RunningMeanStd, StateEntropyBonus, StoredNeighbours

__all__ = ["RunningMeanStd", "StateEntropyBonus", "StoredNeighbours"]
