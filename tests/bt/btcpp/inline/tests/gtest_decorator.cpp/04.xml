    <root BTCPP_format="4">
       <BehaviorTree>
          <ForceFailure>
            <AlwaysFailure/>
          </ForceFailure>
       </BehaviorTree>
    </root>
