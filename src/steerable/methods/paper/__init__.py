"""The paper's method: A2C with SIL and RND learns the task, its walks memory-edited into D_s, a sub-goal network
learns from them and is what a user steers (`steerable train grid|keydoor`)."""
