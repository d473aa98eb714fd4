    <root BTCPP_format="4">
       <BehaviorTree>
          <ForceSuccess>
            <AlwaysFailure/>
          </ForceSuccess>
       </BehaviorTree>
    </root>
