# Tests of the host CLI in tools/.
