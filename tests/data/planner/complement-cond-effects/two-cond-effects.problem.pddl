(define (problem cnd3-1) (:domain cnd3) (:init (q) (r)) (:goal (goal)))
