; AMR logistics domain of the plan_manager (paper: Figs. 4-6, case studies 4.1 and 4.2).
; Parameter lists follow the BT port order of Fig. 6 (orchestrator/planning/actions.py).
; Moves follow the road graph; a move costs its road length (integer-scaled), every
; other action costs 1. (must-precede ?h ?o): ?o may be unloaded only once ?h is at
; its order's destination -- how a HighPriority order comes before a LowPriority one.
; (transfer-point ?l): components are loaded and unloaded only there (not at a dock, nor
; at the pose of a robot caught between locations).
(define (domain amr_logistics)
  (:requirements :strips :typing :disjunctive-preconditions :universal-preconditions :action-costs)
  (:types location robot component)
  (:predicates
    (robot-at ?r - robot ?l - location)
    (docked ?r - robot)
    (undocked ?r - robot)
    (hand-empty ?r - robot)
    (carrying ?r - robot ?o - component)
    (component-at ?o - component ?l - location)
    (road ?from ?to - location)
    (order-destination ?o - component ?l - location)
    (must-precede ?h ?o - component)
    (transfer-point ?l - location))
  (:functions
    (road-length ?from ?to - location) - number
    (total-cost) - number)

  (:action undock
    :parameters (?r - robot)
    :precondition (docked ?r)
    :effect (and (not (docked ?r)) (undocked ?r) (increase (total-cost) 1)))

  (:action move_base
    :parameters (?source ?destination - location ?r - robot)
    :precondition (and (undocked ?r) (robot-at ?r ?source) (road ?source ?destination))
    :effect (and (not (robot-at ?r ?source)) (robot-at ?r ?destination)
                 (increase (total-cost) (road-length ?source ?destination))))

  (:action wait_until_loading
    :parameters (?l - location ?o - component ?r - robot)
    :precondition (and (undocked ?r) (robot-at ?r ?l) (transfer-point ?l) (component-at ?o ?l) (hand-empty ?r))
    :effect (and (not (component-at ?o ?l)) (not (hand-empty ?r)) (carrying ?r ?o)
                 (increase (total-cost) 1)))

  (:action wait_until_unload
    :parameters (?l - location ?o - component ?r - robot)
    :precondition (and (undocked ?r) (robot-at ?r ?l) (transfer-point ?l) (carrying ?r ?o)
                       (forall (?h - component ?d - location)
                         (imply (and (must-precede ?h ?o) (order-destination ?h ?d))
                                (component-at ?h ?d))))
    :effect (and (not (carrying ?r ?o)) (hand-empty ?r) (component-at ?o ?l)
                 (increase (total-cost) 1)))

  (:action dock
    :parameters (?r - robot)
    :precondition (undocked ?r)
    :effect (and (not (undocked ?r)) (docked ?r) (increase (total-cost) 1))))
