# Both bodies' truth at one lamp flash (what the camera renders).
uint8 index        # 0..3 within the cycle
uint8 lamp         # 1 left, 2 centre, 3 right (flash order 2, 1, 3, 2)
ChaseState chase
TargetState target
