"""The learning agent: its networks, their numpy passes, and the updates of A2C, RND, SIL and the inverse module."""
